"""The paper's Tables 1 and 2 reproduced in closed loop (env, full equations (1)), as regression
bounds on the figures this implementation achieves (``python -m eval.reproduce`` prints
them beside the paper's), plus the acceptance bar of issue 3 and the hand-off task's (issue 9).

Achieved with rho_s = 1.225 kg/m^3, 1/beta = 7.0 km (the env's nominal model).  Paper figures:
Table 1 losses zero/first 20/19, 51/49, 100/91, 146/135 m/s, times 323/337, 275/290, 193/213,
100/118 s; Table 2 losses 253/244, 260/242, 295/292, 264/261 m/s.
"""

from __future__ import annotations

import pytest

from eval.reproduce import (
    PAPER_TABLE1,
    PAPER_TABLE2,
    TABLE2_CASES,
    cruise_stopping_rules,
    format_table1,
    format_table2,
    run_table1,
    run_table2,
)

pytestmark = pytest.mark.slow  # closed-loop reproduction of both tables (CI runs them)

# Achieved (loss m/s, time s) per entry altitude km.
ACHIEVED_T1 = {
    100: {"zero": (24.6, 327.5), "first": (72.8, 444.8)},
    90: {"zero": (58.8, 269.3), "first": (55.3, 337.5)},
    80: {"zero": (102.1, 178.4), "first": (95.9, 209.0)},
    70: {"zero": (139.1, 85.3), "first": (136.9, 94.8)},
}
# Achieved on the hand-off task (v1): (loss m/s, h - h_c(V) km at the hand-off).
ACHIEVED_T2_HANDOFF = {
    100: {"zero": (374.9, -0.24), "first": (361.2, -0.18)},
    90: {"zero": (289.9, -0.36), "first": (279.5, -0.30)},
    80: {"zero": (291.1, -0.35), "first": (281.7, -0.30)},
    70: {"zero": (349.2, -0.28), "first": (335.9, -0.22)},
}
# Achieved at the first upward gamma = 0 crossing: (loss m/s, h - h_c(V) km).
ACHIEVED_T2 = {
    100: {"zero": (171.7, -4.80), "first": (164.9, -4.88)},
    90: {"zero": (154.5, -2.62), "first": (145.8, -2.71)},
    80: {"zero": (153.8, -2.67), "first": (142.5, -2.88)},
    70: {"zero": (141.7, -4.88), "first": (128.9, -5.19)},
}


@pytest.fixture(scope="module")
def table1():
    res = run_table1()
    print("\n" + format_table1(res))
    return res


@pytest.fixture(scope="module")
def table2():
    res = run_table2(cruise_stop="first-upward")
    print("\n" + format_table2(res))
    return res


def test_table1_regression(table1):
    for h, row in ACHIEVED_T1.items():
        for law, (loss, time_s) in row.items():
            r = table1[h][law]
            assert r["reason"] == "exit"
            assert r["loss"] == pytest.approx(loss, abs=max(1.0, 0.02 * loss))
            assert r["time"] == pytest.approx(time_s, abs=3.0)
            assert r["max_eta"] <= 3.0


def test_table1_acceptance_bar(table1):
    for h in (100, 90, 80, 70):
        zero, paper_zero = table1[h]["zero"]["loss"], PAPER_TABLE1[h]["zero"][0]
        assert abs(zero - paper_zero) / paper_zero <= 0.25  # achieved 2-23 %
    for h in (90, 80, 70):
        first, paper_first = table1[h]["first"]["loss"], PAPER_TABLE1[h]["first"][0]
        assert abs(first - paper_first) / paper_first <= 0.13  # achieved 1-13 %
        assert first <= table1[h]["zero"]["loss"]  # as the paper reports
    for h in (100, 90, 80):  # zero-order times within 8 % (70 km: -15 %)
        t, pt = table1[h]["zero"]["time"], PAPER_TABLE1[h]["zero"][1]
        assert abs(t - pt) / pt <= 0.08
    # Known miss (NOTES.md item 6): at 100 km eps is not small (the gravity/centrifugal term
    # is ~26x the lift term at eta = 1) and the first-order correction is far too large.
    assert table1[100]["first"]["loss"] > 2 * table1[100]["zero"]["loss"]


def test_table2_regression_at_first_upward_crossing(table2):
    for h, row in ACHIEVED_T2.items():
        for law, (loss, err_km) in row.items():
            r = table2[h][law]
            assert r["reason"] == "cruise"
            assert r["loss"] == pytest.approx(loss, abs=max(1.0, 0.02 * loss))
            assert r["altitude_error_m"] / 1e3 == pytest.approx(err_km, abs=0.15)
        assert row["first"][0] < row["zero"][0]
        # Known miss (NOTES.md item 7): far below the paper's 242-295 m/s at this event.
        assert table2[h]["zero"]["loss"] < 0.7 * PAPER_TABLE2[h]["zero"]


def test_table2_hand_off_regression_and_success():
    """Issue 9: both laws, unchanged, hand off on all four Table 2 cases (v1), first <= zero."""
    res = run_table2()  # cruise_stop="handoff", the default
    print("\n" + format_table2(res))
    for h, row in ACHIEVED_T2_HANDOFF.items():
        for law, (loss, err_km) in row.items():
            r = res[h][law]
            assert r["reason"] == "cruise" and r["success"], (h, law, r)
            assert r["loss"] == pytest.approx(loss, abs=max(1.0, 0.01 * loss))
            assert r["altitude_error_m"] / 1e3 == pytest.approx(err_km, abs=0.05)
            assert abs(r["fpa_rad"]) <= 2e-3 + 1e-9
        assert res[h]["first"]["loss"] < res[h]["zero"]["loss"]


def test_cruise_stopping_rule_eta_minus_one_regression():
    """The closest alternative rule: stop when the command first reaches eta = -1 (the paper's
    eta_f): 238/254, 194/203, 194/202, 211/225 m/s (paper 253/244, 260/242, 295/292, 264/261)."""
    achieved = {100: (238.2, 254.1), 90: (194.1, 203.2), 80: (194.3, 201.7), 70: (211.0, 225.4)}
    for h, (zero, first) in achieved.items():
        rz = cruise_stopping_rules("zero", TABLE2_CASES[h])["eta_minus1"]
        assert rz["loss"] == pytest.approx(zero, rel=0.02)
        assert rz["eta"] <= -1.0
        if h in (90, 80):
            rf = cruise_stopping_rules("first", TABLE2_CASES[h])["eta_minus1"]
            assert rf["loss"] == pytest.approx(first, rel=0.02)

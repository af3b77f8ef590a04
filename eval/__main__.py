"""Command line of the evaluation suite (``python -m eval`` or ``aeroassist-eval``).

::

    python -m eval [--out DIR] [--policies zero,first,...] [--cases pullup_90km,...]
    python -m eval case --task pullup|cruise --entry-altitude-km H --entry-velocity-mps V
                        --entry-fpa-rad G [--exit-altitude-km HF] [--policies ...]
                        [--atmosphere exponential|us76] [--json FILE] [--out DIR (results/case)]
    python -m eval dispersion --task pullup|cruise --n N --seed S [--json FILE] [--out DIR]
                        [--policies ...] [--atmosphere ...] [--sigma-... X]

Without a sub-command: the default suite (all eight paper cases, every registered policy;
unavailable ones are reported as missing), written to ``results/`` (or ``--out``).  Invalid
arguments give a one-line error naming the argument and its allowed range (exit code 2);
Ctrl-C gives one line and exit code 130.

Each run is written into a temporary directory beside ``--out`` and swapped in at the end
(:func:`eval.report.run_directory`): a reader sees the previous run or the new one, never a
mix, and an interrupted run changes nothing.  ``--out`` must be a new or empty directory or
one of eval's (it keeps the other runs' files: ``results/case/``, the dispersion files).
"""

from __future__ import annotations

import argparse
import io
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

# Only the standard library at module level: the project's (numpy, gymnasium, ...) is imported
# inside main(), so that a Ctrl-C during those imports is caught there too (one line, 130).

__all__ = ["main", "build_parser"]

PROG = "aeroassist-eval"
_FPA_MAX = math.pi / 2


def _entry_limits() -> tuple[float, float, float]:
    """(lowest, highest entry altitude [km], highest entry speed [m/s]) of the default env."""
    from aeroassist_env.tasks import MAX_ENTRY_VELOCITY_MPS, EnvConfig

    cfg = EnvConfig()
    return cfg.floor_altitude_m / 1e3, cfg.skip_altitude_m / 1e3, MAX_ENTRY_VELOCITY_MPS


def _cruise_stops() -> tuple[str, ...]:
    try:
        from aeroassist_env.tasks import CRUISE_STOPS
    except ImportError:  # an env without selectable cruise stopping rules
        return ()
    return tuple(CRUISE_STOPS)


def _env_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    return {} if args.cruise_stop is None else {"cruise_stop": args.cruise_stop}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{PROG}: error: {message}\n")


def _number(name: str, lo: float, hi: float, unit: str, open_lo: bool, open_hi: bool) -> Callable:
    lb, rb = ("(" if open_lo else "["), (")" if open_hi else "]")
    allowed = f"a number in {lb}{lo:g}, {hi:g}{rb}{' ' + unit if unit else ''}"

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
        bad = (
            not math.isfinite(x)
            or (x <= lo if open_lo else x < lo)
            or (x >= hi if open_hi else x > hi)
        )
        if bad:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return x

    parse.__name__ = name
    return parse


def _integer(name: str, lo: int, hi: int) -> Callable:
    def parse(text: str) -> int:
        try:
            x = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be an integer in [{lo}, {hi}], got {text!r}"
            ) from None
        if not lo <= x <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer in [{lo}, {hi}], got {text!r}")
        return x

    parse.__name__ = name
    return parse


def _policy_list(text: str) -> list[str]:
    from controllers.registry import POLICY_SPECS

    names = [t.strip() for t in text.split(",") if t.strip()]
    allowed = ", ".join(POLICY_SPECS)
    if not names:
        raise argparse.ArgumentTypeError(f"must be a comma-separated list of: {allowed}")
    for name in names:
        if name not in POLICY_SPECS:
            raise argparse.ArgumentTypeError(f"unknown policy {name!r}; allowed: {allowed}")
    return list(dict.fromkeys(names))


def _case_list(text: str) -> list[str]:
    from aeroassist_env.cases import PAPER_CASES

    slugs = [c.slug for c in PAPER_CASES]
    names = [t.strip() for t in text.split(",") if t.strip()]
    for name in names or [""]:
        if name not in slugs:
            raise argparse.ArgumentTypeError(
                f"unknown case {name!r}; allowed: {', '.join(slugs)} (comma-separated)"
            )
    return names


def _json_file(text: str) -> Path:
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"must be a file path, {text!r} is a directory")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"directory {str(parent)!r} of {text!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise argparse.ArgumentTypeError(f"directory {str(parent)!r} is not writable")
    return path


def _out_dir(text: str) -> Path:
    if not text.strip():
        # Path("") is ".": the run would take over the current directory.
        raise argparse.ArgumentTypeError(f"must be a directory path, got {text!r}")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"must be a directory, {text!r} is a file")
    # The run is written beside the directory and renamed into place: its parent must be
    # writable (or the first existing ancestor, where the parents get created).  Whether the
    # directory may be replaced is checked when the command starts (_check_out).
    probe = Path(os.path.realpath(path)).parent
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK):
        raise argparse.ArgumentTypeError(f"{str(probe)!r} is not writable")
    return path


def _add_common(p: argparse.ArgumentParser, out_default: str | None) -> None:
    p.add_argument(
        "--policies",
        type=_policy_list,
        default=None,
        help="comma-separated policy names (default: all registered)",
    )
    p.add_argument(
        "--atmosphere",
        choices=("exponential", "us76"),
        default="exponential",
        help="truth atmosphere (guidance always uses the nominal exponential model)",
    )
    p.add_argument(
        "--out", type=_out_dir, default=out_default, help="output directory (default: %(default)s)"
    )
    p.add_argument(
        "--cruise-stop",
        choices=_cruise_stops(),
        default=None,
        help="the cruise env's stopping rule (default: the env's default)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _add_entry(p: argparse.ArgumentParser, required: bool) -> None:
    h_lo_km, h_hi_km, v_max = _entry_limits()
    p.add_argument("--task", choices=("pullup", "cruise"), required=True)
    p.add_argument(
        "--entry-altitude-km",
        type=_number("entry-altitude-km", h_lo_km, h_hi_km, "km", True, True),
        required=required,
    )
    p.add_argument(
        "--entry-velocity-mps",
        type=_number("entry-velocity-mps", 0.0, v_max, "m/s", True, False),
        required=required,
    )
    p.add_argument(
        "--entry-fpa-rad",
        type=_number("entry-fpa-rad", -_FPA_MAX, _FPA_MAX, "rad", True, True),
        required=required,
    )
    p.add_argument(
        "--exit-altitude-km",
        type=_number("exit-altitude-km", h_lo_km, h_hi_km, "km", True, True),
        default=None,
        help="pull-up exit altitude (default: the entry altitude)",
    )
    p.add_argument("--json", type=_json_file, default=None, help="write the JSON results here")


def build_parser() -> argparse.ArgumentParser:
    """The CLI's argument parser (sub-commands ``case`` and ``dispersion``)."""
    parser = _Parser(
        prog=PROG,
        description="Compare the guidance policies on the paper's cases (default), on any "
        "entry condition (case) or under Monte Carlo dispersions (dispersion).",
    )
    _add_common(parser, "results")
    parser.add_argument(
        "--cases", type=_case_list, default=None, help="subset of the paper cases (default: all 8)"
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    case = sub.add_parser("case", help="one entry condition, every policy")
    _add_entry(case, required=True)
    _add_common(case, "results/case")

    disp = sub.add_parser("dispersion", help="Monte Carlo: dispersed truth, nominal guidance")
    _add_entry(disp, required=False)
    _add_common(disp, "results")
    disp.add_argument("--n", type=_integer("n", 1, 100000), required=True, help="samples")
    disp.add_argument("--seed", type=_integer("seed", 0, 2**32 - 1), required=True)
    from eval.dispersion import Sigmas

    limits = {"fpa_rad": 0.05, "velocity_mps": 500.0, "density": 1.0, "ballistic": 0.5, "ld": 0.5}
    helps = {
        "fpa_rad": "entry flight-path angle error [rad]",
        "velocity_mps": "entry speed error [m/s]",
        "density": "log-normal sigma of the density bias",
        "ballistic": "log-normal sigma of m/S",
        "ld": "log-normal sigma of (L/D)max",
    }
    for field, hi in limits.items():
        flag = "--sigma-" + field.replace("_", "-")
        disp.add_argument(
            flag,
            type=_number(flag[2:], 0.0, hi, "", False, False),
            default=getattr(Sigmas(), field),
            help=f"1-sigma {helps[field]} (default: %(default)s)",
        )
    return parser


def _factories(names: Sequence[str] | None) -> dict[str, Any]:
    from eval.suite import registry_factories

    return registry_factories(names)


def _print(text: str) -> None:
    sys.stdout.write(text)
    sys.stdout.flush()


def _check_out(args: argparse.Namespace) -> None:
    """Before any work: may the run replace ``--out``?  (OutDirError: one line, exit 2.)"""
    from eval.report import check_out_dir

    check_out_dir(args.out)


def _run_default(args: argparse.Namespace) -> int:
    from aeroassist_env.cases import PAPER_CASES
    from eval.report import terminal_summary, write_report
    from eval.suite import run_suite

    _check_out(args)

    cases = PAPER_CASES if args.cases is None else [c for c in PAPER_CASES if c.slug in args.cases]
    t0 = time.perf_counter()
    runs = run_suite(
        cases,
        _factories(args.policies),
        args.atmosphere,
        progress=not args.quiet,
        env_kwargs=_env_kwargs(args),
    )
    wall = time.perf_counter() - t0
    paths = write_report(
        runs, args.out, extra={"wall_s": wall, "truth_atmosphere": args.atmosphere}
    )
    _print(terminal_summary(runs))
    _print(
        f"\nwrote {args.out}/ (results.json, table1.md, table2.md, summary.csv, "
        f"{len(paths['figures'])} figures) in {wall:.1f} s\n"
    )
    return 0


def _entry_case(args: argparse.Namespace) -> Any:
    from aeroassist_env.cases import Case

    if args.task == "cruise" and args.exit_altitude_km is not None:
        raise _UsageError("argument --exit-altitude-km: only valid with --task pullup")
    exit_m = None
    if args.task == "pullup":
        exit_km = args.entry_altitude_km if args.exit_altitude_km is None else args.exit_altitude_km
        exit_m = exit_km * 1e3
    from aeroassist_env.tasks import EnvConfig, validate_entry

    h, v, g = args.entry_altitude_km * 1e3, args.entry_velocity_mps, args.entry_fpa_rad
    try:
        validate_entry(EnvConfig(task=args.task), h, v, g, exit_m)
    except ValueError as exc:  # the parser checks the same ranges; keep the env's word final
        raise _UsageError(str(exc)) from None
    return Case(args.task, h, v, g, exit_m)


class _UsageError(Exception):
    pass


def _run_case(args: argparse.Namespace) -> int:
    from aeroassist_env.cases import PAPER_CASES
    from eval.report import (
        atomic_write_text,
        json_dumps,
        markdown_table,
        results_document,
        terminal_summary,
        write_report,
    )
    from eval.suite import run_suite

    case = _entry_case(args)
    _check_out(args)
    # A paper entry condition keeps its paper numbers beside ours.
    for paper_case in PAPER_CASES:
        if paper_case.options() == case.options():
            case = paper_case
            break
    t0 = time.perf_counter()
    runs = run_suite(
        [case],
        _factories(args.policies),
        args.atmosphere,
        progress=not args.quiet,
        env_kwargs=_env_kwargs(args),
    )
    wall = time.perf_counter() - t0
    extra = {"wall_s": wall, "truth_atmosphere": args.atmosphere}
    json_text = None if args.json is None else json_dumps(results_document(runs, extra))
    inside = {}  # a --json file inside the output directory is one of the run's files
    if args.json is not None and _in_dir(args.json, args.out):
        inside[args.json.name] = json_text.encode("utf-8")
    paths = write_report(runs, args.out, extra=extra, all_figures=True, extra_files=inside)
    if args.json is not None and not inside:
        atomic_write_text(args.json, json_text)
    _print(terminal_summary(runs) + "\n" + markdown_table(runs, case.task))
    written = f"{args.out}/ ({len(paths['figures'])} figures)"
    if args.json is not None:
        written += f" and {args.json}"
    _print(f"\n{case.label}: {wall:.1f} s; wrote {written}\n")
    return 0


def _run_dispersion(args: argparse.Namespace) -> int:
    from aeroassist_env.cases import Case
    from eval.dispersion import Sigmas, default_case, run_dispersion, summary_text, write_histogram
    from eval.report import (
        atomic_write_bytes,
        atomic_write_text,
        json_dumps,
        run_directory,
        to_jsonable,
    )
    from eval.schema import DISPERSION_SCHEMA, validate

    given = [args.entry_altitude_km, args.entry_velocity_mps, args.entry_fpa_rad]
    if all(v is None for v in given):
        if args.exit_altitude_km is not None:
            raise _UsageError(
                "argument --exit-altitude-km: needs --entry-altitude-km/-velocity-mps/-fpa-rad"
            )
        case = default_case(args.task)
    elif any(v is None for v in given):
        raise _UsageError(
            "arguments --entry-altitude-km, --entry-velocity-mps, --entry-fpa-rad: give all "
            "three or none (default: the paper's figure case of the task)"
        )
    else:
        case = _entry_case(args)
        assert isinstance(case, Case)
    _check_out(args)
    sigmas = Sigmas(
        args.sigma_fpa_rad,
        args.sigma_velocity_mps,
        args.sigma_density,
        args.sigma_ballistic,
        args.sigma_ld,
    )
    t0 = time.perf_counter()
    summary, arrays = run_dispersion(
        args.task,
        args.n,
        args.seed,
        _factories(args.policies),
        case,
        sigmas,
        args.atmosphere,
        progress=not args.quiet,
        env_kwargs=_env_kwargs(args),
    )
    summary["wall_s"] = time.perf_counter() - t0
    doc = to_jsonable(summary)
    validate(doc, DISPERSION_SCHEMA)
    out = Path(args.out)
    stem = f"dispersion_{args.task}"
    json_path = args.json if args.json is not None else out / f"{stem}.json"
    json_inside = args.json is None or _in_dir(args.json, out)
    import numpy as np

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    # One run, swapped in whole (eval.report.run_directory): json, histogram and samples.
    with run_directory(out, stem) as stage:
        if json_inside:
            atomic_write_text(stage / json_path.name, json_dumps(doc))
        write_histogram(summary, arrays, stage / f"{stem}_hist.png")
        atomic_write_bytes(stage / f"{stem}_samples.npz", buf.getvalue())
    if not json_inside:
        atomic_write_text(json_path, json_dumps(doc))
    hist = out / f"{stem}_hist.png"
    _print(summary_text(summary))
    _print(f"\nwrote {json_path}, {hist} in {summary['wall_s']:.1f} s\n")
    return 0


def _in_dir(path: Path, directory: Path) -> bool:
    """Whether the file ``path`` lies directly in ``directory`` (symlinks resolved)."""
    return os.path.realpath(path.parent if str(path.parent) else ".") == os.path.realpath(directory)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 invalid arguments, 130 interrupted)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        # Ctrl-C: one line, no traceback.  A run is swapped into its output directory whole
        # at the end (eval.report.run_directory), so an unfinished one changed nothing there.
        sys.stderr.write(f"{PROG}: interrupted; an unfinished run leaves its output as it was\n")
        return 130


def _main(argv: Sequence[str] | None) -> int:
    from eval.report import OutDirError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "case":
            return _run_case(args)
        if args.command == "dispersion":
            return _run_dispersion(args)
        return _run_default(args)
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except _UsageError as exc:
        # Invalid combinations found after parsing: one line, exit code 2.
        sys.stderr.write(f"{PROG}: error: {exc}\n")
        return 2
    except OutDirError as exc:
        sys.stderr.write(f"{PROG}: error: argument --out: {exc}\n")
        return 2


if __name__ == "__main__":
    sys.exit(main())

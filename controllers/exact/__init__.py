"""Exact optimal solution of the aeroassisted maneuvers (paper: "Optimization Problem", eqs. 4-7,
and "Exact Solution") by a direct method, and the policies that fly it.

* :mod:`controllers.exact.problem`: the problem (pull-up (7a), cruise (7b-c)/(22a-b)), its
  scaling and options, the Hermite-Simpson transcription;
* :mod:`controllers.exact.result`: :class:`ExactSolution`, the result of a solve;
* :mod:`controllers.exact.guesses`: the initial guesses (laws, constant eta, altitude hold);
* :mod:`controllers.exact.solve`: :func:`solve_exact`, single and multi-start;
* :mod:`controllers.exact.policies`: :class:`ExactPolicy`, :class:`RecedingHorizonExactPolicy`
  and :func:`make_policy` (the registry's factory).

Import the public names from ``controllers.exact``.
"""

from controllers.exact.guesses import (
    CRUISE_CONSTANT_ETAS,
    Guess,
    constant_eta_cruise_guess,
    cruise_starts,
    law_guess,
    simple_guess,
    zero_order_guess,
)
from controllers.exact.policies import ExactPolicy, RecedingHorizonExactPolicy, make_policy
from controllers.exact.problem import (
    CRUISE_FPA_MARGIN,
    CRUISE_TOL_MARGIN_M,
    DEFAULT_INTERVALS,
    FPA_SCALE_RAD,
    H_SCALE_M,
    T_SCALE_S,
    V_SCALE_MPS,
    Scaling,
    SolverOptions,
    scaled_rhs_function,
    terminal_functions,
)
from controllers.exact.result import ExactSolution
from controllers.exact.solve import solve_exact

__all__ = [
    "DEFAULT_INTERVALS",
    "SolverOptions",
    "ExactSolution",
    "Scaling",
    "solve_exact",
    "simple_guess",
    "zero_order_guess",
    "law_guess",
    "constant_eta_cruise_guess",
    "cruise_starts",
    "ExactPolicy",
    "RecedingHorizonExactPolicy",
    "make_policy",
    "Guess",
    "scaled_rhs_function",
    "terminal_functions",
    # Scales and margins (imported by controllers.indirect; public in the single module too).
    "V_SCALE_MPS",
    "FPA_SCALE_RAD",
    "H_SCALE_M",
    "T_SCALE_S",
    "CRUISE_TOL_MARGIN_M",
    "CRUISE_FPA_MARGIN",
    "CRUISE_CONSTANT_ETAS",
]

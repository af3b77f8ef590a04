"""The command line's description: the flags of ``python -m eval`` (entry, output, policies,
the env settings generated from :class:`aeroassist_env.config.EnvConfig`) and their parsing and
validation (one-line errors naming the argument, exit code 2).  :mod:`eval.__main__` runs
what they describe.

Only the standard library at module level (the project's packages are imported inside the
functions), so that a Ctrl-C during those imports is caught by ``main`` (one line, 130).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import inspect
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["build_parser", "PROG"]

PROG = "aeroassist-eval"

# The entry flags, by the name validate_entry gives the value in its errors.
_ENTRY_FLAGS = {
    "entry_altitude_m": "--entry-altitude-km",
    "entry_velocity_mps": "--entry-velocity-mps",
    "entry_fpa_rad": "--entry-fpa-rad",
    "exit_altitude_m": "--exit-altitude-km",
}
# EnvConfig fields with a flag of their own: the task (--task, per sub-command; the default
# suite flies both).  Fields of other than scalar type get no generated flag: the models (the
# truth atmosphere is --atmosphere), the envelope, the exit altitude (--exit-altitude-km).
_OWN_FLAGS = ("task",)
_SCALAR_TYPES = {"float": float, "int": int, "str": str}


@dataclasses.dataclass(frozen=True)
class _EnvFlag:
    """One env-setting flag, generated from an :class:`EnvConfig` field."""

    field: str
    kind: type
    default: Any
    choices: tuple[str, ...] | None
    help: str

    @property
    def flag(self) -> str:
        return "--" + self.field.replace("_", "-")


@functools.lru_cache(maxsize=1)
def _env_flags() -> tuple[_EnvFlag, ...]:
    """The env-setting flags: every scalar (float, int, str) field of EnvConfig but
    :data:`_OWN_FLAGS`, with its type, default, fixed set of values and docstring."""
    from aeroassist_env.tasks import CRUISE_STOPS, EnvConfig

    choices = {"cruise_stop": tuple(CRUISE_STOPS)}
    docs = _attribute_docs(EnvConfig.__doc__ or "")
    flags = []
    for f in dataclasses.fields(EnvConfig):
        # Annotations are strings under ``from __future__ import annotations``.
        kind = _SCALAR_TYPES.get(
            f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        )
        if kind is None or f.name in _OWN_FLAGS or not f.init:
            continue
        text = docs.get(f.name, f.name)
        text = f"{text} (EnvConfig.{f.name} = {f.default!r})".replace("%", "%%")
        flags.append(_EnvFlag(f.name, kind, f.default, choices.get(f.name), text))
    return tuple(flags)


def _attribute_docs(doc: str) -> dict[str, str]:
    """First sentence of each entry of a numpydoc ``Attributes`` section (``name : type``
    then the indented description), markup removed."""
    entries: dict[str, list[str]] = {}
    name = None
    for line in inspect.cleandoc(doc).splitlines():
        m = re.match(r"(\w+) : \S", line)
        if m:
            name = m.group(1)
            entries[name] = []
        elif name is not None and line.startswith(" "):
            entries[name].append(line.strip())
        elif line.strip():
            name = None
    out = {}
    for key, lines in entries.items():
        text = re.sub(r":\w+:`~?([^`]+)`", r"\1", " ".join(lines)).replace("``", "")
        end = re.search(r"(?<!e\.g)(?<!i\.e)\.(\s|$)", text)
        out[key] = text if end is None else text[: end.start() + 1]
    return out


def _env_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The env settings given on the command line (EnvConfig fields; the rest: the env's)."""
    kwargs = {}
    for f in _env_flags():
        value = getattr(args, f.field, None)
        if value is not None:
            kwargs[f.field] = value
    return kwargs


def _env_config(args: argparse.Namespace, task: str) -> Any:
    """The EnvConfig of ``task`` with the settings given: constructing it validates them (its
    ValueError names the field and its range: the error of that field's flag)."""
    from aeroassist_env.tasks import EnvConfig

    kwargs = _env_kwargs(args)
    try:
        return EnvConfig(task=task, **kwargs)
    except ValueError as exc:
        message = str(exc)
        named = re.search(r"EnvConfig\.(\w+)", message)
        flag = next((f.flag for f in _env_flags() if named and f.field == named.group(1)), None)
        raise _UsageError(f"argument {flag}: {message}" if flag else message) from None


def _validate_entry(
    cfg: Any, h: float, v: float, g: float, exit_m: float | None, where: str | None = None
) -> None:
    """:func:`validate_entry` under ``cfg``; its ValueError as a usage error, on the entry flag
    it names (``where`` None: the entry came from the flags) or on ``where``."""
    from aeroassist_env.tasks import validate_entry

    try:
        validate_entry(cfg, h, v, g, exit_m)
    except ValueError as exc:
        message = str(exc)
        if where is None:
            flag = _ENTRY_FLAGS.get(message.split(" ", 1)[0])
            where = None if flag is None else f"argument {flag}"
        raise _UsageError(message if where is None else f"{where}: {message}") from None


def _validate_case(cfg: Any, case: Any) -> None:
    """A paper case's entry under the settings given (e.g. above --floor-altitude-m)."""
    exit_m = case.exit_or_entry_altitude_m if case.task == "pullup" else None
    h, v, g = case.entry_altitude_m, case.entry_velocity_mps, case.entry_fpa_rad
    _validate_entry(cfg, h, v, g, exit_m, where=f"case {case.slug}")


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


def _float(name: str) -> Callable:
    """A number (its range is the env's to check: EnvConfig, validate_entry)."""

    def parse(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None

    parse.__name__ = name
    return parse


def _int(name: str) -> Callable:
    """An integer (its range is the env's to check: EnvConfig)."""

    def parse(text: str) -> int:
        try:
            return int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None

    parse.__name__ = name
    return parse


class _NameList(tuple):
    """``choices=`` of a comma-separated list flag: a list is in it when each name is."""

    def __contains__(self, value: object) -> bool:
        if isinstance(value, list):
            return all(tuple.__contains__(self, v) for v in value)
        return tuple.__contains__(self, value)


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
    from controllers.registry import POLICY_SPECS

    p.add_argument(
        "--policies",
        type=_policy_list,
        choices=_NameList(POLICY_SPECS),
        metavar="NAME[,NAME...]",
        default=None,
        help="comma-separated policy names, of: %(choices)s (default: all registered)",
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
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    group = p.add_argument_group(
        "env settings",
        "fields of aeroassist_env.tasks.EnvConfig (default: the env's); checked by EnvConfig",
    )
    for f in _env_flags():
        if f.choices is not None:
            typed: dict[str, Any] = {"choices": f.choices}
        elif f.kind is int:
            typed = {"type": _int(f.flag[2:]), "metavar": "N"}
        elif f.kind is float:
            typed = {"type": _float(f.flag[2:]), "metavar": "X"}
        else:
            typed = {"metavar": "TEXT"}
        group.add_argument(f.flag, dest=f.field, default=None, help=f.help, **typed)


def _add_entry(p: argparse.ArgumentParser, required: bool) -> None:
    from aeroassist_env.tasks import TASKS

    p.add_argument("--task", choices=TASKS, required=True)
    for flag, what in (
        ("--entry-altitude-km", "entry altitude h_i [km]"),
        ("--entry-velocity-mps", "entry speed V_i [m/s]"),
        ("--entry-fpa-rad", "entry flight-path angle gamma_i [rad]"),
    ):
        p.add_argument(flag, type=_float(flag[2:]), required=required, help=what)
    p.add_argument(
        "--exit-altitude-km",
        type=_float("exit-altitude-km"),
        default=None,
        help="pull-up exit altitude (default: the entry altitude)",
    )
    p.add_argument("--json", type=_json_file, default=None, help="write the JSON results here")


def build_parser() -> argparse.ArgumentParser:
    """The CLI's argument parser (sub-commands ``case`` and ``dispersion``)."""
    from aeroassist_env.cases import PAPER_CASES

    parser = _Parser(
        prog=PROG,
        description="Compare the guidance policies on the paper's cases (default), on any "
        "entry condition (case) or under Monte Carlo dispersions (dispersion).",
    )
    _add_common(parser, "results")
    parser.add_argument(
        "--cases",
        type=_case_list,
        choices=_NameList(c.slug for c in PAPER_CASES),
        metavar="CASE[,CASE...]",
        default=None,
        help="comma-separated subset of the paper cases, of: %(choices)s (default: all 8)",
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    case = sub.add_parser("case", help="one entry condition, every policy")
    _add_entry(case, required=True)
    _add_common(case, "results/case")

    disp = sub.add_parser("dispersion", help="Monte Carlo: dispersed truth, nominal guidance")
    _add_entry(disp, required=False)
    _add_common(disp, "results")
    disp.add_argument("--n", type=_integer("n", 1, 10**7), required=True, help="samples")
    disp.add_argument("--seed", type=_integer("seed", 0, 2**32 - 1), required=True)
    disp.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="fly the chunks in this process (local) or as Ray tasks (ray: the optional extra "
        "aeroassist[ray]); same seed and chunk: identical per-sample results",
    )
    disp.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="--backend ray: attach to the Ray cluster at ADDR (host:port, or auto); default: "
        "start Ray on this machine",
    )
    from eval.dispersion import DEFAULT_CHUNK

    disp.add_argument(
        "--chunk",
        type=_integer("chunk", 1, 10**7),
        default=None,
        metavar="N",
        help=f"samples per chunk: one vector env, one Ray task (default {DEFAULT_CHUNK})",
    )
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


class _UsageError(Exception):
    pass

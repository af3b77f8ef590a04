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

The env settings are flags generated from :class:`aeroassist_env.tasks.EnvConfig`: one per
scalar field (``--control-dt-s``, ``--rk4-substeps``, ``--cruise-stop``, ``--max-time-s``, ...,
named after the field; ``task`` is ``--task``), default the env's.  They are validated by
constructing the EnvConfig, and the entry by :func:`aeroassist_env.tasks.validate_entry` with
that configuration (their ValueError is the one-line error); the settings given reach the env
and results.json (``env_kwargs``, ``env_config``).

Each run is written into a temporary directory beside ``--out`` and swapped in at the end
(:func:`eval.atomic.run_directory`): a reader sees the previous run or the new one, never a
mix, and an interrupted run changes nothing.  ``--out`` must be a new or empty directory or
one of eval's (it keeps the other runs' files: ``results/case/``, the dispersion files).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import inspect
import io
import math
import os
import re
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

# Only the standard library at module level: the project's (numpy, gymnasium, ...) is imported
# inside main(), so that a Ctrl-C during those imports is caught there too (one line, 130).

__all__ = ["main", "build_parser"]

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
    from eval.atomic import check_out_dir

    check_out_dir(args.out)


def _run_default(args: argparse.Namespace) -> int:
    from aeroassist_env.cases import PAPER_CASES
    from eval.report import write_report
    from eval.suite import run_suite
    from eval.tables import terminal_summary

    cases = PAPER_CASES if args.cases is None else [c for c in PAPER_CASES if c.slug in args.cases]
    configs = {task: _env_config(args, task) for task in dict.fromkeys(c.task for c in cases)}
    for c in cases:
        _validate_case(configs[c.task], c)
    _check_out(args)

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
    h, v, g = args.entry_altitude_km * 1e3, args.entry_velocity_mps, args.entry_fpa_rad
    # validate_entry under the settings given (e.g. --floor-altitude-m) is the one range check.
    _validate_entry(_env_config(args, args.task), h, v, g, exit_m)
    return Case(args.task, h, v, g, exit_m)


class _UsageError(Exception):
    pass


def _run_case(args: argparse.Namespace) -> int:
    from aeroassist_env.cases import PAPER_CASES
    from eval.atomic import atomic_write_text, json_dumps
    from eval.report import results_document, write_report
    from eval.suite import run_suite
    from eval.tables import markdown_table, terminal_summary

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
    from eval.atomic import (
        atomic_write_bytes,
        atomic_write_text,
        json_dumps,
        run_directory,
        to_jsonable,
    )
    from eval.dispersion import Sigmas, default_case, run_dispersion, summary_text, write_histogram
    from eval.schema import DISPERSION_SCHEMA, validate

    given = [args.entry_altitude_km, args.entry_velocity_mps, args.entry_fpa_rad]
    if all(v is None for v in given):
        if args.exit_altitude_km is not None:
            raise _UsageError(
                "argument --exit-altitude-km: needs --entry-altitude-km/-velocity-mps/-fpa-rad"
            )
        case = default_case(args.task)
        _validate_case(_env_config(args, args.task), case)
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
    # One run, swapped in whole (eval.atomic.run_directory): json, histogram and samples.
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
        # at the end (eval.atomic.run_directory), so an unfinished one changed nothing there.
        sys.stderr.write(f"{PROG}: interrupted; an unfinished run leaves its output as it was\n")
        return 130


def _main(argv: Sequence[str] | None) -> int:
    from eval.atomic import OutDirError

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

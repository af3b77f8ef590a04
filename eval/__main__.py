"""Command line of the evaluation suite (``python -m eval`` or ``aeroassist-eval``).

::

    python -m eval [--out DIR] [--policies zero,first,...] [--cases pullup_90km,...]
    python -m eval case --task pullup|cruise --entry-altitude-km H --entry-velocity-mps V
                        --entry-fpa-rad G [--exit-altitude-km HF] [--policies ...]
                        [--atmosphere exponential|us76] [--json FILE] [--out DIR (results/case)]
    python -m eval dispersion --task pullup|cruise --n N --seed S [--json FILE] [--out DIR]
                        [--policies ...] [--atmosphere ...] [--sigma-... X]
                        [--backend local|ray] [--address ADDR] [--chunk N]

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

``dispersion --backend ray`` flies the chunks of samples as Ray tasks (Ray started on this
machine, or the cluster at ``--address``); without Ray installed it is a one-line error
naming the extra to install (exit code 2).

Each run is written into a temporary directory beside ``--out`` and swapped in at the end
(:func:`eval.atomic.run_directory`): a reader sees the previous run or the new one, never a
mix, and an interrupted run changes nothing.  ``--out`` must be a new or empty directory or
one of eval's (it keeps the other runs' files: ``results/case/``, the dispersion files).
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

# Only the standard library at module level: the project's (numpy, gymnasium, ...) is imported
# inside main(), so that a Ctrl-C during those imports is caught there too (one line, 130).
from eval.cli import (
    PROG,
    _env_config,
    _env_kwargs,
    _UsageError,
    _validate_case,
    _validate_entry,
    build_parser,
)

__all__ = ["main", "build_parser"]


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
    if args.address is not None and args.backend != "ray":
        raise _UsageError("argument --address: only valid with --backend ray")
    _check_out(args)
    if args.backend == "ray":
        from aeroassist_env.distributed import RayUnavailable, init_ray

        try:
            init_ray(args.address)
        except RayUnavailable as exc:
            raise _UsageError(f"argument --backend: {exc}") from None
        except ConnectionError as exc:
            raise _UsageError(f"argument --address: {exc}") from None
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
        backend=args.backend,
        chunk=args.chunk,
        address=args.address,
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

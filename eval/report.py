"""Reports of an evaluation run: the results.json document and the writing of every file.

:func:`results_document` builds and validates results.json (schema 1, :mod:`eval.schema`);
:func:`write_report` writes one run's files into the output directory as one run
(:func:`eval.atomic.run_directory`): results.json, table1.md, table2.md, summary.csv
(:mod:`eval.tables`), trajectories.npz and the figures (:mod:`eval.figures`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from eval.atomic import (
    atomic_write_bytes,
    atomic_write_text,
    json_dumps,
    run_directory,
    to_jsonable,
)
from eval.figures import write_figures, write_trajectories
from eval.schema import RESULTS_SCHEMA, validate
from eval.suite import CaseRun, constants, package_version
from eval.tables import markdown_table, summary_csv

__all__ = ["results_document", "write_report"]


# -- results.json ----------------------------------------------------------------------------
def _run_constants(runs: Sequence[CaseRun]) -> dict[str, Any]:
    """The constants block from the configurations the runs used (not the defaults)."""
    configs = [r.config for r in runs if r.config is not None]
    stops = sorted({str(r.cruise_stop) for r in runs if r.case.task == "cruise"})
    stop = None if not stops else (stops[0] if len(stops) == 1 else ", ".join(stops))
    return constants(configs[0] if configs else None, cruise_stop=stop)


def results_document(runs: Sequence[CaseRun], extra: dict[str, Any] | None = None) -> dict:
    """The results.json document (schema 1), validated before it is returned."""
    doc: dict[str, Any] = {
        "schema": 1,
        "package_version": package_version(),
        "constants": _run_constants(runs),
        "cases": [run.as_json() for run in runs],
    }
    if extra:
        doc.update(extra)
    doc = to_jsonable(doc)
    validate(doc, RESULTS_SCHEMA)
    return doc


def write_report(
    runs: Sequence[CaseRun],
    out_dir: str | os.PathLike,
    extra: dict[str, Any] | None = None,
    all_figures: bool = False,
    extra_files: dict[str, bytes] | None = None,
) -> dict[str, Any]:
    """Write every output file into ``out_dir``, as one run (:func:`eval.atomic.run_directory`: a
    reader never sees a mix of two runs); returns ``{"results": path, ..., "figures": [paths]}``.

    ``extra_files``: more files of the run, ``{name: bytes}`` (e.g. the ``--json`` copy when
    it lies in ``out_dir``).
    """
    out = Path(out_dir)
    doc = results_document(runs, extra)
    with run_directory(out, "report") as stage:
        staged: dict[str, Any] = {
            "results": atomic_write_text(stage / "results.json", json_dumps(doc)),
            "table1": atomic_write_text(stage / "table1.md", markdown_table(runs, "pullup")),
            "table2": atomic_write_text(stage / "table2.md", markdown_table(runs, "cruise")),
            "summary": atomic_write_text(stage / "summary.csv", summary_csv(runs)),
            "trajectories": write_trajectories(runs, stage),
        }
        staged["figures"] = write_figures(runs, stage, all_cases=all_figures)
        for name, data in (extra_files or {}).items():
            atomic_write_bytes(stage / name, data)
    paths: dict[str, Any] = {k: out / v.name for k, v in staged.items() if k != "figures"}
    paths["figures"] = [out / f.name for f in staged["figures"]]
    return paths

"""Atomic output of eval: files, whole runs and strict JSON.

Every file is written atomically (a temporary file in the same directory, then
:func:`os.replace`), and so is every run: :func:`run_directory` writes the run into a temporary
directory beside the output directory and swaps it in at the end, so a reader sees either the
previous run or the new one, never new tables beside old figures, and an interrupted run leaves
the previous results intact.

The output directory is eval's: a run replaces the files of the previous run of its kind (the
report of the suite or of ``case``; each task's dispersion files) and keeps the other entries
(e.g. ``results/case/`` and the dispersion files beside the suite's report in ``results/``),
which are listed in the directory's :data:`RUN_MANIFEST`.  A directory that is neither new,
empty nor eval's (no manifest, entries eval does not write) is refused: a run never takes
over a directory holding the user's own files.

:func:`json_dumps` / :func:`to_jsonable`: the strict JSON (no NaN) of every JSON file eval
writes.
"""

from __future__ import annotations

import contextlib
import ctypes
import fnmatch
import io
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "RUN_MANIFEST",
    "OutDirError",
    "check_out_dir",
    "run_directory",
    "atomic_write_text",
    "atomic_write_bytes",
    "atomic_savefig",
    "json_dumps",
    "to_jsonable",
]


# -- atomic writes ---------------------------------------------------------------------------
def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same directory + os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_savefig(fig: Any, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Render a matplotlib figure to PNG in memory, then write it atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())


# -- atomic runs -----------------------------------------------------------------------------
RUN_MANIFEST = ".aeroassist-eval.json"
"""File in an output directory listing, per kind of run, the files of its last run."""

# What eval writes, by kind of run, for directories written before the manifest existed.
_LEGACY_FILES = {
    "report": (
        "results.json",
        "table1.md",
        "table2.md",
        "summary.csv",
        "trajectories.npz",
        "fig*_*.png",
        "*_altitude.png",
        "*_velocity.png",
        "*_eta.png",
    ),
    "dispersion": ("dispersion_*.json", "dispersion_*_hist.png", "dispersion_*_samples.npz"),
}
_TEMP_FILES = (".*.tmp", ".*.run-*", ".*.old-*")  # ours, left by a killed process


def _legacy_kind_files(kind: str) -> tuple[str, ...]:
    if kind == "report":
        return _LEGACY_FILES["report"]
    task = kind.removeprefix("dispersion_")
    return (
        f"dispersion_{task}.json",
        f"dispersion_{task}_hist.png",
        f"dispersion_{task}_samples.npz",
    )


def _read_manifest(out: Path) -> dict[str, list[str]] | None:
    try:
        doc = json.loads((out / RUN_MANIFEST).read_text())
        runs = doc["runs"]
        if isinstance(runs, dict) and all(isinstance(v, list) for v in runs.values()):
            return {str(k): [str(n) for n in v] for k, v in runs.items()}
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def _looks_like_eval_output(path: Path) -> bool:
    """Every entry is something eval writes (a directory written before the manifest)."""
    patterns = [p for group in _LEGACY_FILES.values() for p in group] + list(_TEMP_FILES)
    for entry in path.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            if _read_manifest(entry) is None and not _looks_like_eval_output(entry):
                return False
        elif not any(fnmatch.fnmatchcase(entry.name, p) for p in patterns):
            return False
    return True


class OutDirError(ValueError):
    """The output directory cannot be replaced by a run (:func:`check_out_dir`)."""


def check_out_dir(out_dir: str | os.PathLike) -> Path:
    """Raise ValueError unless a run may replace ``out_dir``: a new or empty directory, or one
    eval wrote (its :data:`RUN_MANIFEST`, or only files eval writes).  Returns the real path."""
    if not str(out_dir).strip():
        raise OutDirError("the output directory must be a non-empty path")
    out = Path(os.path.realpath(out_dir))
    if out.exists() and not out.is_dir():
        raise OutDirError(f"output directory {str(out_dir)!r} is a file")
    if out.parent == out:
        raise OutDirError(f"output directory {str(out_dir)!r} is a file system root")
    if out.is_dir() and _read_manifest(out) is None and not _looks_like_eval_output(out):
        raise OutDirError(
            f"output directory {str(out_dir)!r} holds files eval did not write (no "
            f"{RUN_MANIFEST}): a run replaces its output directory, so give a new or empty "
            "directory, or one of eval's"
        )
    return out


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)


def _carry(src: Path, dst: Path) -> None:
    """Put ``src`` (an entry of the old directory) into the new one, leaving the old intact:
    hard links where possible (no data copied), else copies."""
    if src.is_dir() and not src.is_symlink():
        shutil.copytree(src, dst, symlinks=True, copy_function=_link_or_copy)
    elif src.is_symlink():
        os.symlink(os.readlink(src), dst)
    else:
        _link_or_copy(str(src), str(dst))


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    at_fdcwd, rename_exchange = -100, 2
    return fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold Ctrl-C until the block is done (the swap must not stop half-way)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[Any] = []
    previous = signal.signal(signal.SIGINT, lambda *a: caught.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _swap_in(stage: Path, out: Path) -> None:
    """Make ``stage`` the directory ``out`` (the old one, if any, is removed)."""
    with _sigint_deferred():
        if not os.path.lexists(out):
            os.rename(stage, out)
            return
        if _exchange(stage, out):  # one atomic step: no instant without ``out``
            shutil.rmtree(stage, ignore_errors=True)  # the old run, now under the stage name
            return
        backup = out.parent / f".{out.name}.old-{stage.name.rsplit('-', 1)[-1]}"
        os.rename(out, backup)
        try:
            os.rename(stage, out)
        except BaseException:
            os.rename(backup, out)
            raise
        shutil.rmtree(backup, ignore_errors=True)


def _dir_mode(out: Path) -> int:
    """The old directory's permissions, or a new directory's (0777 less the umask)."""
    try:
        return out.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o777 & ~umask


@contextlib.contextmanager
def run_directory(out_dir: str | os.PathLike, kind: str) -> Iterator[Path]:
    """Write one run atomically: yields a temporary directory beside ``out_dir`` to write the
    run's files into; on success it becomes ``out_dir`` (in one rename), on any error or
    interrupt it is deleted and ``out_dir`` is left as it was.

    ``kind`` names the run's files in :data:`RUN_MANIFEST`: the previous files of that kind
    are dropped, every other entry of the old directory is carried over (hard links).  Two
    runs must not write into one directory at the same time.
    """
    out = check_out_dir(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.run-", dir=out.parent))
    os.chmod(stage, _dir_mode(out))  # mkdtemp's 0700 would make the results private
    try:
        yield stage
        new_files = sorted(p.name for p in stage.iterdir())
        runs: dict[str, list[str]] = {}
        if out.is_dir():
            manifest = _read_manifest(out)
            if manifest is not None and kind in manifest:
                previous = set(manifest[kind])
            else:
                previous = {
                    p.name
                    for p in out.iterdir()
                    if any(fnmatch.fnmatchcase(p.name, g) for g in _legacy_kind_files(kind))
                }
            for entry in sorted(out.iterdir()):
                name = entry.name
                if name == RUN_MANIFEST or name in previous or name in new_files:
                    continue
                if any(fnmatch.fnmatchcase(name, g) for g in _TEMP_FILES):
                    continue
                _carry(entry, stage / name)
            kept = {p.name for p in stage.iterdir()}
            for other, names in (manifest or {}).items():
                if other != kind and [n for n in names if n in kept]:
                    runs[other] = [n for n in names if n in kept]
        runs[kind] = new_files
        atomic_write_text(stage / RUN_MANIFEST, json.dumps({"runs": runs}, indent=2) + "\n")
        _swap_in(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def to_jsonable(x: Any) -> Any:
    """numpy scalars/arrays -> Python; NaN/inf -> None (JSON has neither)."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return [to_jsonable(v) for v in x.tolist()]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


def json_dumps(doc: Any) -> str:
    """Strict JSON (no NaN) with 2-space indentation."""
    return json.dumps(to_jsonable(doc), indent=2, allow_nan=False) + "\n"

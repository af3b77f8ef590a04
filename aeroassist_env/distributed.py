"""Ray glue shared by ``eval`` (Monte Carlo dispersions as Ray tasks) and ``training`` (sweeps
scheduled by Ray Tune): starting or attaching to Ray, a clear error when it is not installed,
and a map over independent calls with a progress bar over completed ones.

Ray is an optional extra (``pip install 'aeroassist[ray]'``); nothing here imports it at module
import time.  Without an address Ray starts on this machine (``num_cpus`` workers); with one
(``ray start --head`` prints it, e.g. ``10.0.0.1:6379``, or ``auto``) it attaches to that
cluster, whose nodes must have the same version of this project installed.

:func:`local_map` and :func:`ray_map` run the same function on the same arguments and yield
``(index, result, error)``: the caller puts the results in index order, so the two backends
give the same output for the same input (the work is split by index, never re-drawn per
worker).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "BACKENDS",
    "RayUnavailable",
    "import_ray",
    "init_ray",
    "local_map",
    "ray_map",
    "MapStats",
]

BACKENDS = ("local", "ray")
INSTALL_HINT = "pip install 'aeroassist[ray]'  (or: pip install 'ray[default,tune]')"


class RayUnavailable(ImportError):
    """``--backend ray`` was asked for but Ray is not installed (or fails to import)."""


def import_ray(what: str = "--backend ray") -> Any:
    """The ``ray`` module, or :class:`RayUnavailable` with the install command."""
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailable(
            f"{what} needs Ray, which is not installed ({exc}); install the optional extra: "
            f"{INSTALL_HINT}"
        ) from None
    return ray


def import_tune(what: str = "--backend ray") -> Any:
    """``ray.tune``, or :class:`RayUnavailable` naming the ``tune`` extra."""
    import_ray(what)
    try:
        from ray import tune
    except ImportError as exc:
        raise RayUnavailable(
            f"{what} needs Ray Tune, which is not installed ({exc}); install: {INSTALL_HINT}"
        ) from None
    return tune


def init_ray(
    address: str | None = None, num_cpus: int | None = None, what: str = "--backend ray"
) -> Any:
    """Start Ray on this machine (``address`` None; ``num_cpus`` workers, default all cores)
    or attach to the cluster at ``address``; a session already running is reused.

    Returns the ``ray`` module.  A cluster that cannot be reached raises ConnectionError with
    the address in the message.
    """
    ray = import_ray(what)
    if ray.is_initialized():
        return ray
    # The project's own packages are installed on every node (editable or not); Ray must not
    # upload the working directory, and its per-worker log echo would drown the progress bar.
    kwargs: dict[str, Any] = {"log_to_driver": False, "configure_logging": False}
    if address is None:
        kwargs.update(num_cpus=num_cpus or os.cpu_count() or 1, include_dashboard=False)
    else:
        kwargs["address"] = address
    try:
        ray.init(**kwargs)
    except ConnectionError as exc:
        raise ConnectionError(f"cannot attach to the Ray cluster at {address!r}: {exc}") from exc
    return ray


def cluster_cpus() -> int:
    """CPUs of the running Ray session (all nodes)."""
    import ray

    return int(ray.cluster_resources().get("CPU", 0))


@dataclass
class MapStats:
    """What a map did: calls, wall time and the summed time spent inside the calls."""

    calls: int = 0
    wall_s: float = 0.0
    call_s: float = 0.0
    workers: int = 1


def _timed(fn: Callable[..., Any], *args: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def local_map(
    fn: Callable[..., Any],
    calls: Sequence[tuple[Any, ...]],
    shared: tuple[Any, ...] = (),
    progress: bool = False,
    desc: str | None = None,
    stats: MapStats | None = None,
) -> Iterator[tuple[int, Any, BaseException | None]]:
    """``fn(*shared, *calls[i])`` for each ``i``, in this process, in order; yields
    ``(i, result, None)`` or ``(i, None, exception)`` (one failed call does not stop the rest)."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    with tqdm(total=len(calls), disable=not progress, desc=desc, leave=False) as bar:
        for i, args in enumerate(calls):
            try:
                out, dt = _timed(fn, *shared, *args)
            except Exception as exc:  # noqa: BLE001 (reported to the caller, per call)
                yield i, None, exc
            else:
                if stats is not None:
                    stats.call_s += dt
                yield i, out, None
            bar.update(1)
    if stats is not None:
        stats.calls += len(calls)
        stats.wall_s += time.perf_counter() - t0


def ray_map(
    fn: Callable[..., Any],
    calls: Sequence[tuple[Any, ...]],
    shared: tuple[Any, ...] = (),
    progress: bool = False,
    desc: str | None = None,
    stats: MapStats | None = None,
    num_cpus_per_call: float = 1.0,
) -> Iterator[tuple[int, Any, BaseException | None]]:
    """:func:`local_map` as Ray tasks on the running session (:func:`init_ray` first).

    The ``shared`` arguments are put into the object store once (every task gets a reference,
    not a copy in its arguments); the calls are all submitted at once and Ray schedules them
    on the free CPUs.  Yields in completion order, with a progress bar over completed calls.
    A task's exception is yielded as its cause (not Ray's wrapper) where Ray keeps it.
    """
    import ray
    from tqdm import tqdm

    t0 = time.perf_counter()
    remote = ray.remote(num_cpus=num_cpus_per_call, max_retries=0)(_timed)
    fn_ref = ray.put(fn)
    shared_refs = [ray.put(x) for x in shared]
    index = {remote.remote(fn_ref, *shared_refs, *args): i for i, args in enumerate(calls)}
    pending = list(index)
    if stats is not None:
        stats.workers = max(stats.workers, cluster_cpus())
    try:
        with tqdm(total=len(calls), disable=not progress, desc=desc, leave=False) as bar:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    i = index[ref]
                    try:
                        out, dt = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:
                        cause = getattr(exc, "cause", None)
                        yield i, None, cause if isinstance(cause, BaseException) else exc
                    except Exception as exc:  # noqa: BLE001 (worker died, object lost, ...)
                        yield i, None, exc
                    else:
                        if stats is not None:
                            stats.call_s += dt
                        yield i, out, None
                    bar.update(1)
    finally:
        for ref in pending:  # the caller stopped early (Ctrl-C, error): do not leave work behind
            ray.cancel(ref, force=True)
    if stats is not None:
        stats.calls += len(calls)
        stats.wall_s += time.perf_counter() - t0


def parallel_map(
    backend: str,
    fn: Callable[..., Any],
    calls: Sequence[tuple[Any, ...]],
    shared: tuple[Any, ...] = (),
    progress: bool = False,
    desc: str | None = None,
    stats: MapStats | None = None,
) -> Iterator[tuple[int, Any, BaseException | None]]:
    """:func:`local_map` (``backend="local"``) or :func:`ray_map` (``"ray"``)."""
    if backend == "local":
        return local_map(fn, calls, shared, progress, desc, stats)
    if backend == "ray":
        return ray_map(fn, calls, shared, progress, desc, stats)
    raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")

"""Map a study's task over its points: a local process pool, or a Dask cluster.

Both run each point in a fresh worker process with the same code, so a grid gives the
same numbers bit for bit wherever it runs (the tasks are deterministic; nothing depends
on which worker takes which point or in which order they finish).  Results come back in
grid order as ``{"values": {key: value}, **summary}`` rows; a point whose task raised,
or whose worker died, is ``{"values": …, "error": "…"}``.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from ..errors import BeamrigError

Progress = Callable[[int, int], None]  #: ``progress(done, total)``


def default_workers() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def run_grid(task: Callable[[dict[str, Any]], dict[str, Any]], points: list[dict[str, Any]], *,
             workers: int | None = None, scheduler: str | None = None,
             progress: Progress | None = None) -> list[dict[str, Any]]:
    """Run ``task(values)`` for every point; the rows in grid order.

    Parameters
    ----------
    task
        Picklable; returns the point's summary (or ``{"error": line}``).
    workers
        Local worker processes (default: every CPU); ignored with ``scheduler``.
    scheduler
        ``tcp://HOST:PORT`` of a ``dask.distributed`` scheduler: the points go there.
    progress
        Called with (done, total) as points finish.
    """
    if not points:
        return []
    if scheduler is not None:
        results = _on_dask(task, points, scheduler, progress)
    else:
        results = _on_pool(task, points, workers or default_workers(), progress)
    return [{"values": dict(values), **result} for values, result in zip(points, results)]


def _on_pool(task, points, workers: int, progress: Progress | None) -> list[dict[str, Any]]:
    if workers < 1:
        raise BeamrigError(f"--workers must be ≥ 1, got {workers}")
    results: list[dict[str, Any] | None] = [None] * len(points)
    # spawn: fresh interpreters like a cluster's workers (no forked numba or lock state)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(points)), mp_context=ctx,
                             initializer=one_blas_thread) as pool:
        futures = {pool.submit(task, values): i for i, values in enumerate(points)}
        for done, future in enumerate(as_completed(futures), 1):
            results[futures[future]] = _outcome(future)
            if progress is not None:
                progress(done, len(points))
    return results


def _on_dask(task, points, scheduler: str, progress: Progress | None) -> list[dict[str, Any]]:
    try:
        from dask.distributed import Client, as_completed as dask_completed
    except ModuleNotFoundError as exc:
        raise BeamrigError("--scheduler needs dask.distributed: pip install 'beamrig[cluster]'") from exc
    from .. import __version__

    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:  # ValueError: an address dask cannot parse
        raise BeamrigError(f"--scheduler {scheduler}: cannot connect ({' '.join(str(exc).split())})") from exc
    with client:
        versions = client.run(_beamrig_version)
        if not versions:
            raise BeamrigError(f"--scheduler {scheduler}: the cluster has no workers")
        stale = sorted(w for w, v in versions.items() if v != __version__)
        if stale:
            raise BeamrigError(f"--scheduler {scheduler}: workers run another beamrig "
                               f"({versions[stale[0]]} on {stale[0]}, here {__version__})")
        # each worker JIT-compiles the kernels on its first point (numba cache=True keeps
        # them in its own cache for the next points and the next study)
        client.run(one_blas_thread)
        futures = client.map(task, points, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[dict[str, Any] | None] = [None] * len(points)
        for done, future in enumerate(dask_completed(futures), 1):
            results[index[future.key]] = _outcome(future)
            if progress is not None:
                progress(done, len(points))
    return results


def one_blas_thread() -> None:
    """A worker's BLAS on one thread: the points are the parallelism (N workers × N BLAS
    threads would oversubscribe the cores the workers already fill).  numpy's and scipy's
    OpenBLAS are loaded first: threadpoolctl limits the libraries loaded when it runs."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)


def _beamrig_version() -> str:
    from .. import __version__
    return __version__


def _outcome(future) -> dict[str, Any]:
    """A finished point's summary, or its worker's failure as the error line."""
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - a dead worker fails its point only
        return {"error": f"worker failed: {type(exc).__name__}: {' '.join(str(exc).split())}"}

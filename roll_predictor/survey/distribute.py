"""Run one function over many jobs on ``dask.distributed`` (the only module importing Dask).

:func:`dask_client` connects to an existing scheduler (``tcp://HOST:8786``; its workers need
roll_predictor installed) or starts a :class:`distributed.LocalCluster` of ``workers``
single-threaded worker processes (default: one per core) with no dashboard, and closes what it
started. :func:`run_all` submits one task per job and hands each result to ``on_result`` in
the order they finish, so results can be written as they arrive.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
from typing import Any, Callable, Iterator, Sequence, TypeVar

Job = TypeVar("Job")


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """Yield a ``distributed.Client`` of ``scheduler``, else of a new ``LocalCluster``."""
    from distributed import Client, LocalCluster

    if scheduler is not None and workers is not None:
        raise ValueError("give --workers (a local cluster) or --scheduler, not both")
    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    if n < 1:
        raise ValueError(f"--workers = {n} must be >= 1")
    with warnings.catch_warnings():
        # the scheduler's HTTP routes fall back to a free port when 8787 is taken: not news
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client


def run_all(client: Any, fn: Callable[[Job], Any], jobs: Sequence[Job],
            on_result: Callable[[Job, Any], None],
            on_error: Callable[[Job, BaseException], None] | None = None) -> None:
    """Run ``fn(job)`` for every job on ``client``; ``on_result(job, result)`` as each ends.

    A task that raises (or whose worker died) goes to ``on_error(job, exception)`` and the
    others go on; without ``on_error`` it re-raises here, after the results that ended before.
    """
    from distributed import as_completed

    futures = {client.submit(fn, job, pure=False): job for job in jobs}
    for future in as_completed(futures):
        job = futures[future]
        if future.status == "error" and on_error is not None:
            on_error(job, future.exception())
        else:
            on_result(job, future.result())


def map_ordered(client: Any, fn: Callable[[Job], Any], jobs: Sequence[Job],
                on_result: Callable[[Job, Any], None] | None = None) -> list[Any]:
    """Results of ``fn`` over ``jobs`` in job order (:func:`run_all` underneath)."""
    results: dict[int, Any] = {}
    index = {id(job): k for k, job in enumerate(jobs)}

    def keep(job: Job, result: Any) -> None:
        results[index[id(job)]] = result
        if on_result is not None:
            on_result(job, result)
    run_all(client, fn, jobs, keep)
    return [results[k] for k in range(len(jobs))]


def evaluate_on_dask(jobs: Sequence[Any], workers: int | None = None,
                     scheduler: str | None = None) -> list[dict[str, Any]]:
    """Return ``evaluate``'s summaries of ``jobs`` computed on Dask, in job order.

    ``jobs`` are :class:`roll_predictor.bag.evaluate.EvalJob`; a bar over bags on stderr.
    """
    from ..bag.evaluate import evaluate_one
    from ..bag.progress import Progress

    progress = Progress()
    progress.register(job.name for job in jobs)
    try:
        with dask_client(workers, scheduler) as client:
            return map_ordered(client, evaluate_one, jobs,
                               lambda job, _: progress.update(job.name, 1, 1))
    finally:
        progress.close()

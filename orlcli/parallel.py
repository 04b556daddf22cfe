"""The trial executor: run independent tasks serially or on local processes.

Tasks are ``(index, payload)``; the worker function must be a module-level
function of the payload (so it can be pickled) that derives all randomness
from the payload's seed. Results come back in task order whatever the number
of workers, so output is identical for ``workers=1`` and ``workers=N``.
``on_result`` sees each result as it finishes (used to append to a resume log).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


#: Each worker is one core's worth of work; nested BLAS/OpenMP threads would oversubscribe.
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Set the thread variables while workers are spawned, so they hold before numpy loads.

    A spawned worker re-imports the parent's main module (and numpy with it) before any
    initializer runs, so the variables must already be in the environment it inherits.
    """
    saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    for name in _THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    # On Ctrl-C or an error, do not wait for running tasks: their results would be dropped.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()


def run_tasks(
    fn: Callable[[T], R],
    payloads: Sequence[T],
    workers: int = 1,
    on_result: Callable[[int, R], Any] | None = None,
) -> list[R]:
    """Apply ``fn`` to every payload; return the results in payload order.

    ``workers == 1`` runs in this process. More workers use a process pool
    (``spawn`` start method, so no state leaks from the parent); at most
    ``len(payloads)`` processes are started. ``on_result`` sees every result that
    finished, also those that finished just before an interruption.
    """
    results: list[Any] = [None] * len(payloads)
    if workers <= 1 or len(payloads) <= 1:
        for i, payload in enumerate(payloads):
            results[i] = fn(payload)
            if on_result is not None:
                on_result(i, results[i])
        return results
    context = multiprocessing.get_context("spawn")
    n_proc = min(workers, len(payloads))
    with _single_threaded_children():
        pool = ProcessPoolExecutor(n_proc, mp_context=context)
        pending: dict[Future, int] = {pool.submit(fn, p): i for i, p in enumerate(payloads)}

    def collect(future: Future) -> None:
        i = pending.pop(future)
        results[i] = future.result()
        if on_result is not None:
            on_result(i, results[i])

    try:
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                collect(future)
    except BaseException:
        for future in [f for f in pending if f.done() and not f.cancelled()]:
            if future.exception() is None:
                collect(future)
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return results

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
import sys
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """All cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _limit_threads() -> None:
    # Each worker is one core's worth of work; nested BLAS/torch threads would oversubscribe.
    # Set before numpy or torch load in the fresh (spawned) worker, so both honour it, and
    # without importing torch here: a worker that never needs torch must not pay for it.
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


def run_tasks(
    fn: Callable[[T], R],
    payloads: Sequence[T],
    workers: int = 1,
    on_result: Callable[[int, R], Any] | None = None,
) -> list[R]:
    """Apply ``fn`` to every payload; return the results in payload order.

    ``workers == 1`` runs in this process. More workers use a process pool
    (``spawn`` start method, so no state leaks from the parent); at most
    ``len(payloads)`` processes are started.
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
    with ProcessPoolExecutor(n_proc, mp_context=context, initializer=_limit_threads) as pool:
        pending: dict[Future, int] = {pool.submit(fn, p): i for i, p in enumerate(payloads)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    i = pending.pop(future)
                    results[i] = future.result()
                    if on_result is not None:
                        on_result(i, results[i])
        except BaseException:
            for future in pending:
                future.cancel()
            raise
    return results


def chunked(items: Iterable[T], size: int) -> list[list[T]]:
    """Split items into lists of at most ``size`` (for batching many small tasks)."""
    out: list[list[T]] = []
    for item in items:
        if not out or len(out[-1]) == size:
            out.append([])
        out[-1].append(item)
    return out

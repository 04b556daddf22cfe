"""The trial executor: run independent tasks serially or on local processes.

Tasks are ``(index, payload)``; the worker function must be a module-level
function of the payload (so it can be pickled) that derives all randomness
from the payload's seed. Results come back in task order whatever the number
of workers, so output is identical for ``workers=1`` and ``workers=N``.
``on_result`` sees each result as it finishes (used to append to a resume log).

With ``dask_address`` the tasks run on a Dask distributed cluster instead (the optional
extra ``pip install -e ".[dask]"``): one Dask task per payload, results still in payload
order and identical to a local run, because every task carries its own seed.
``check_dask_address`` refuses a malformed or unreachable scheduler address, a peer that
is not a scheduler, and a scheduler no worker joins, with a ``ConfigError`` within a
timeout, so a command can check ``--dask`` before it starts. A scheduler lost while
the tasks run, or no worker connected to it for longer than the worker timeout (the
command's ``--dask-timeout``), is a ``ClusterLost``: a ``RunError`` that unwinds like an
interruption, so the finished tasks stay delivered and the run can be resumed.
"""

from __future__ import annotations

import asyncio
import logging
import math
import multiprocessing
import os
import re
import signal
import struct
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager, suppress
from multiprocessing.process import BaseProcess
from typing import Any, TypeVar

from orlcli.errors import ConfigError, RunError, check_range

T = TypeVar("T")
R = TypeVar("R")


#: Most worker processes any command starts.
MAX_WORKERS = 256


def check_workers(workers: int) -> None:
    """Refuse a process count outside 1..``MAX_WORKERS`` (results never depend on it)."""
    check_range("workers", workers, 1, MAX_WORKERS, f"an integer from 1 to {MAX_WORKERS}")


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


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)
        time.sleep(0.5)


def _worker_start(parent_pid: int) -> None:
    """First code of every worker: leave Ctrl-C and SIGTERM to the parent, never outlive it.

    Ctrl-C reaches the whole process group, and so does SIGTERM from Slurm or a container
    runtime; the parent alone handles them, and kills its workers (``_stop_pool``), so a
    worker never dies under the parent, which would then see a broken pool instead of the
    signal. If the parent is killed outright (SIGKILL), the kernel's parent-death signal,
    or else a watcher thread, ends the worker.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux
        pass
    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _stop_pool(pool: ProcessPoolExecutor, processes: Sequence[BaseProcess]) -> None:
    # On Ctrl-C or an error, do not wait for running tasks: their results would be dropped.
    # The workers ignore SIGTERM (``_worker_start``), so they are killed.
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.kill()


#: Seconds to wait for a Dask scheduler to answer before the address is refused.
DASK_TIMEOUT_S = 10.0
#: Seconds to wait for a first worker to join the scheduler (``--dask-timeout``).
DASK_WORKER_TIMEOUT_S = 30.0


def run_tasks(
    fn: Callable[[T], R],
    payloads: Sequence[T],
    workers: int = 1,
    on_result: Callable[[int, R], Any] | None = None,
    dask_address: str | None = None,
    dask_timeout_s: float | None = None,
    dask_worker_timeout_s: float | None = None,
) -> list[R]:
    """Apply ``fn`` to every payload; return the results in payload order.

    ``workers == 1`` runs in this process. More workers use a process pool
    (``spawn`` start method, so no state leaks from the parent); at most
    ``len(payloads)`` processes are started. ``on_result`` sees every result that
    finished, also those that finished just before an interruption.

    With ``dask_address`` (``tcp://HOST:PORT``) the tasks run on that Dask scheduler's
    workers and ``workers`` is ignored; see ``run_on_dask`` (and its timeouts, which left
    at None are those the address was last checked with).
    """
    if dask_address is not None:
        return run_on_dask(
            fn, payloads, dask_address, on_result, dask_timeout_s, dask_worker_timeout_s
        )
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
        others = set(multiprocessing.active_children())
        pool = ProcessPoolExecutor(
            n_proc, mp_context=context, initializer=_worker_start, initargs=(os.getpid(),)
        )
        pending: dict[Future, int] = {pool.submit(fn, p): i for i, p in enumerate(payloads)}
        # The pool keeps its processes to itself; it starts them as tasks are submitted,
        # never after the last one, so the children new since then are all of them.
        processes = [p for p in multiprocessing.active_children() if p not in others]

    def collect(future: Future) -> None:
        i = pending.pop(future)
        results[i] = future.result()
        if on_result is not None:
            on_result(i, results[i])

    try:
        # as_completed waits on every future once; a wait() per result would walk all the
        # pending futures each time, quadratic in a sweep of tens of thousands of trials.
        for future in as_completed(list(pending)):
            collect(future)
    except BaseException:
        for future in [f for f in pending if f.done() and not f.cancelled()]:
            if future.exception() is None:
                collect(future)
        _stop_pool(pool, processes)
        raise
    pool.shutdown(wait=True)
    return results


# ----------------------------------------------------------------------------- Dask


#: What ``--dask`` accepts, for the one-line error message.
DASK_ACCEPTS = "the address of a reachable Dask scheduler, e.g. tcp://127.0.0.1:8786"
_DASK_EXTRA = 'install the extra: pip install -e ".[dask]"'
# tcp:// or tls:// (TLS settings come from the Dask config), a host name, an IPv4 address or
# a bracketed IPv6 address, and a port. inproc:// is refused: it only reaches this process.
_ADDRESS = re.compile(
    r"(?P<scheme>tcp|tls)://"
    r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?)"
    r":(?P<port>[0-9]{1,5})"
)


#: The libraries that log on their own while we use distributed (tornado is its event loop).
_CHATTY = ("distributed", "tornado")


@contextmanager
def _quiet_distributed() -> Iterator[None]:
    """Silence distributed's logging while we use it; the levels come back afterwards.

    Every failure that matters reaches the caller as an exception, which the CLI prints
    as one line; distributed would log it too, with tracebacks (35 lines for a lost
    scheduler), besides its retries and event-loop warnings. Some of its loggers
    (``distributed.client``) have levels of their own, so each existing one is set.
    """
    names = {n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] in _CHATTY}
    loggers = [logging.getLogger(name) for name in sorted({*_CHATTY, *names})]
    saved = [(logger, logger.level) for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in saved:
            logger.setLevel(level)


def _import_distributed(address: str) -> Any:
    try:
        import distributed
    except ImportError:
        raise ConfigError("dask", f"{DASK_ACCEPTS}; {_DASK_EXTRA}", address) from None
    return distributed


NOT_A_SCHEDULER = "not a Dask scheduler"
#: Most bytes of the first message we read from a would-be scheduler (its handshake, about
#: 60 bytes): distributed would allocate whatever length the peer sends (8 bytes 0xff: 3 EiB).
_HANDSHAKE_MAX_BYTES = 64 * 1024
_LENGTH = struct.Struct("Q")  # distributed's frame counts and lengths: native unsigned 64-bit


async def _read_handshake(reader: asyncio.StreamReader) -> str | None:
    """Why the peer's first message is not a distributed handshake, or None when it is.

    A distributed server speaks first: an 8-byte length, then that many bytes holding a
    frame count, the frame lengths and a msgpack dict such as ``{"compression": None,
    "python": (3, 11, 7), "pickle-protocol": 5}``. Nothing larger than the cap is read.
    """
    import msgpack

    (size,) = _LENGTH.unpack(await reader.readexactly(_LENGTH.size))
    if not 2 * _LENGTH.size <= size <= _HANDSHAKE_MAX_BYTES:
        return NOT_A_SCHEDULER
    body = await reader.readexactly(size)
    (frames,) = _LENGTH.unpack_from(body)
    start = _LENGTH.size * (1 + frames)
    if not 1 <= frames <= 16 or start > size:
        return NOT_A_SCHEDULER
    (first,) = _LENGTH.unpack_from(body, _LENGTH.size)
    if start + first > size:
        return NOT_A_SCHEDULER
    try:
        info = msgpack.loads(body[start : start + first], raw=False)
    except Exception:  # garbage: msgpack has many ways to refuse it
        return NOT_A_SCHEDULER
    if not isinstance(info, dict) or "pickle-protocol" not in info:
        return NOT_A_SCHEDULER
    return None


def _worker_count(identity: dict[str, Any]) -> int:
    count = identity.get("n_workers")
    return count if isinstance(count, int) else len(identity.get("workers") or {})


async def _probe(
    address: str, host: str, port: int, timeout_s: float, worker_timeout_s: float
) -> str | None:
    """Why ``address`` is not a usable scheduler, or None when one with a worker answered."""
    from distributed.comm import connect
    from distributed.security import Security

    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    args = Security().get_connection_args("client")
    ssl_context = args.get("ssl_context") if address.startswith("tls://") else None
    if address.startswith("tls://") and ssl_context is None:
        return "tls:// needs the TLS settings of the Dask configuration"
    # Our own connection first: a closed port is refused at once (distributed retries a
    # refused connection until its timeout), and the peer's first message is read with a
    # size cap, so a peer speaking another protocol cannot make us allocate from its bytes.
    try:
        reader, writer = await asyncio.wait_for(
            asyncio.open_connection(host, port, ssl=ssl_context), timeout_s
        )
    except TimeoutError:
        return f"no answer within {timeout_s:g} s"
    except ConnectionRefusedError:
        return "connection refused"
    except OSError as exc:
        return (exc.strerror or str(exc) or type(exc).__name__).lower()
    try:
        why = await asyncio.wait_for(_read_handshake(reader), max(0.1, deadline - loop.time()))
    except asyncio.IncompleteReadError:
        why = f"{NOT_A_SCHEDULER} (it closed the connection)"
    finally:
        writer.close()
        with suppress(OSError):
            await writer.wait_closed()
    if why is not None:
        return why
    # Then ask for its identity (a worker speaks the same protocol), and wait for a
    # worker: tasks sent to a scheduler without workers would wait forever.
    remaining = max(0.1, deadline - loop.time())
    comm = await asyncio.wait_for(connect(address, timeout=remaining, **args), remaining)
    try:

        async def identity() -> Any:
            await comm.write({"op": "identity", "reply": True})
            return await asyncio.wait_for(comm.read(), timeout_s)

        reply = await identity()
        if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
            return NOT_A_SCHEDULER
        workers_deadline = loop.time() + worker_timeout_s
        while _worker_count(reply) < 1:
            if loop.time() >= workers_deadline:
                return f"no workers joined it within {worker_timeout_s:g} s"
            await asyncio.sleep(min(0.2, max(0.0, workers_deadline - loop.time())))
            reply = await identity()
    finally:
        comm.abort()
    return None


def _probe_within(
    address: str, host: str, port: int, timeout_s: float, worker_timeout_s: float
) -> str | None:
    """Run ``_probe`` on a daemon thread: even a hanging name lookup cannot block the caller."""
    outcome: dict[str, str | None] = {}

    def target() -> None:
        try:
            outcome["reason"] = asyncio.run(
                _probe(address, host, port, timeout_s, worker_timeout_s)
            )
        except TimeoutError:
            outcome["reason"] = f"no answer within {timeout_s:g} s"
        except OSError as exc:
            outcome["reason"] = str(exc) or type(exc).__name__
        except BaseException as exc:  # a peer speaking another protocol fails in odd ways
            detail = f"{type(exc).__name__}: {exc}"
            outcome["reason"] = f"no Dask scheduler answered ({detail[:100]})"

    thread = threading.Thread(target=target, name="orl-dask-probe", daemon=True)
    thread.start()
    thread.join(timeout_s + worker_timeout_s + 1.0)
    if thread.is_alive() or "reason" not in outcome:
        return f"no answer within {timeout_s:g} s"
    return outcome["reason"]


#: The timeouts each accepted address was last checked with: a command checks ``--dask``
#: with its ``--dask-timeout`` before it starts, and its tasks then run with the same.
_CHECKED: dict[str, tuple[float, float]] = {}


def check_dask_address(
    address: str,
    timeout_s: float = DASK_TIMEOUT_S,
    worker_timeout_s: float = DASK_WORKER_TIMEOUT_S,
) -> None:
    """Refuse ``address`` unless a Dask scheduler answers there within ``timeout_s`` seconds
    and has a worker within ``worker_timeout_s`` seconds more.

    Raises ``ConfigError`` with field ``dask`` when the address is not
    ``tcp://HOST:PORT`` (or ``tls://``), when nothing (or something other than a
    scheduler) answers in time, when no worker joins in time, or when the
    ``distributed`` package is not installed. Returns within about
    ``timeout_s + worker_timeout_s`` seconds, whatever the network does.
    """
    if not isinstance(address, str):
        raise ConfigError("dask", DASK_ACCEPTS, address)
    match = _ADDRESS.fullmatch(address.strip())
    if match is None or not 1 <= int(match["port"]) <= 65535:
        raise ConfigError("dask", DASK_ACCEPTS, address)
    for name, value in (("timeout_s", timeout_s), ("worker_timeout_s", worker_timeout_s)):
        if isinstance(value, bool) or not (isinstance(value, int | float) and value > 0):
            raise ValueError(f"{name} must be > 0, got {value!r}")
    _import_distributed(address)
    host = match["host"].strip("[]")
    with _quiet_distributed():
        reason = _probe_within(
            address.strip(), host, int(match["port"]), float(timeout_s), float(worker_timeout_s)
        )
    if reason is not None:
        raise ConfigError("dask", DASK_ACCEPTS, f"{address}: {reason}")
    _CHECKED[address.strip()] = (float(timeout_s), float(worker_timeout_s))


class ClusterLost(RunError, KeyboardInterrupt):
    """The Dask cluster went away mid-run: its scheduler, or every worker for too long.

    A ``RunError`` (exit 1) that unwinds like an interruption, past any ``except
    Exception``, to where a command keeps its finished trials and names ``--resume``.
    """


#: Seconds between two questions to the scheduler about its workers while tasks run.
_WORKER_POLL_S = 0.5
#: Seconds to wait for the scheduler's answer to one such question.
_WORKER_QUERY_S = 5.0
#: Seconds to sleep while no task has finished (a finished one wakes nothing: polled).
_IDLE_S = 0.05


class _WorkerWatch:
    """Counts the scheduler's workers while tasks run; says when none was seen for too long."""

    def __init__(self, client: Any, timeout_s: float) -> None:
        self.client = client
        self.timeout_s = timeout_s
        self.asked = -math.inf
        self.none_since: float | None = None

    def workers(self) -> int | None:
        """The number of workers the scheduler knows, or None when it does not answer."""
        try:
            identity = self.client.sync(
                self.client.scheduler.identity, n_workers=0, callback_timeout=_WORKER_QUERY_S
            )
        except Exception:  # no answer, or the connection is gone (then the futures say so)
            return None
        return _worker_count(identity) if isinstance(identity, dict) else None

    def expired(self) -> bool:
        """Whether no worker has been connected for longer than the timeout (asks at most
        every ``_WORKER_POLL_S`` seconds)."""
        now = time.monotonic()
        if now - self.asked >= _WORKER_POLL_S:
            count = self.workers()
            self.asked = now = time.monotonic()
            if count is not None and count > 0:
                self.none_since = None
            elif count == 0 and self.none_since is None:
                self.none_since = now
        return self.none_since is not None and now - self.none_since > self.timeout_s


def _task_key(fn: Callable[..., Any], i: int, payload: Any) -> str:
    """A key unique within the run and the same in every run of the same tasks."""
    from dask.base import tokenize

    return f"orl-{getattr(fn, '__name__', 'task')}-{i}-{tokenize(fn, payload)}"


def run_on_dask(
    fn: Callable[[T], R],
    payloads: Sequence[T],
    address: str,
    on_result: Callable[[int, R], Any] | None = None,
    timeout_s: float | None = None,
    worker_timeout_s: float | None = None,
) -> list[R]:
    """``run_tasks`` on the Dask scheduler at ``address``: one task per payload.

    The address is checked first (``check_dask_address``: ``ConfigError`` when
    malformed, unreachable, or without a worker). ``fn`` and the payloads are pickled
    by reference, so the workers need the same ``orlcli`` installed. Results come back
    in payload order; ``on_result`` sees each as it arrives. A task that raises
    re-raises here, after the other tasks are cancelled; on Ctrl-C (or any error) the
    outstanding tasks are cancelled too, and results already handed to ``on_result``
    stay delivered. A scheduler lost while running, or no worker connected to it for
    longer than ``worker_timeout_s`` (a worker that joins within it lets the tasks go
    on), is a ``ClusterLost``, in one line. A timeout left at None is the one the
    address was last checked with (a command's ``--dask-timeout``), else the default.
    """
    if not payloads:
        return []
    checked = _CHECKED.get(address.strip(), (DASK_TIMEOUT_S, DASK_WORKER_TIMEOUT_S))
    timeout_s = checked[0] if timeout_s is None else timeout_s
    worker_timeout_s = checked[1] if worker_timeout_s is None else worker_timeout_s
    check_dask_address(address, timeout_s, worker_timeout_s)
    distributed = _import_distributed(address)
    results: list[Any] = [None] * len(payloads)
    with _quiet_distributed():
        try:
            client = distributed.Client(address.strip(), timeout=timeout_s, set_as_default=False)
        except Exception as exc:  # the scheduler went away since the check
            raise RunError(f"cannot connect to the Dask scheduler at {address}: {exc}") from exc
        pending: dict[Any, int] = {}

        def unfinished() -> str:
            return f"{len(pending)} of {len(payloads)} tasks unfinished"

        def lost() -> ClusterLost:
            return ClusterLost(f"lost the Dask scheduler at {address} with {unfinished()}")

        try:
            try:
                for i, payload in enumerate(payloads):
                    future = client.submit(fn, payload, key=_task_key(fn, i, payload), pure=False)
                    pending[future] = i
            except (OSError, distributed.comm.CommClosedError) as exc:
                raise lost() from exc
            # The results are fetched in the background: a result lost with its worker
            # before it reached us is computed again by the next worker, and meanwhile this
            # loop goes on watching for one.
            finished = distributed.as_completed(list(pending), loop=client.loop, with_results=True)
            watch = _WorkerWatch(client, worker_timeout_s)
            while not finished.is_empty():
                batch = finished.next_batch(block=False)
                if not batch:
                    if watch.expired():
                        raise ClusterLost(
                            f"no worker connected to the Dask scheduler at {address} for "
                            f"{worker_timeout_s:g} s, with {unfinished()}"
                        )
                    time.sleep(_IDLE_S)
                for future, result in batch:
                    # The client cancels every future when the scheduler goes away; a task
                    # that raised is in state "error" and re-raises its own exception.
                    if future.cancelled() or isinstance(result, CancelledError):
                        raise lost()
                    if future.status == "error":
                        future.result()
                    i = pending.pop(future)
                    results[i] = result
                    future.release()  # the cluster may drop the result now
                    if on_result is not None:
                        on_result(i, results[i])
        except BaseException:
            if pending:
                with suppress(Exception):  # the connection may be gone; closing below still runs
                    client.cancel(list(pending))
            raise
        finally:
            pending.clear()
            client.close()
    return results

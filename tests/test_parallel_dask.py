"""The Dask path of the trial executor, on the session's real ``LocalCluster`` on loopback.

Task functions come from importable modules (``orlcli`` or the standard library):
functions of this test module cannot be pickled under ``--import-mode=importlib``.
Every test here that talks to a cluster or a subprocess is ``slow``.
"""

from __future__ import annotations

import dataclasses
import math
import socket
import sys
import time

import pytest

from orlcli.errors import ConfigError
from orlcli.experiments.doublepole import DoublePoleConfig, run_trial, trial_specs
from orlcli.parallel import check_dask_address, run_tasks

distributed = pytest.importorskip("distributed")


def _scheduler_tasks(address: str) -> dict:
    """The tasks the scheduler at ``address`` knows; the session's LocalCluster runs it here."""
    from distributed.scheduler import Scheduler

    (scheduler,) = [s for s in Scheduler._instances if s.address == address]
    return scheduler.tasks


def _timeless(results: list) -> list:
    # wall_s is timing only; every other field must match exactly.
    return [dataclasses.replace(r, wall_s=0.0) for r in results]


@pytest.mark.slow
def test_real_trials_through_dask_equal_a_serial_run(dask_scheduler: str) -> None:
    config = DoublePoleConfig(
        optimizers=("cma", "random", "nac"),
        sigma0=(1.0,),
        theta_max=(5.0,),
        alpha=(0.1,),
        nac_sigma=(1.0,),
        trials=2,
        budget=200,
        seed=11,
    )
    specs = trial_specs(config)
    serial = run_tasks(run_trial, specs, workers=1)
    seen: list[int] = []
    remote = run_tasks(
        run_trial, specs, on_result=lambda i, r: seen.append(i), dask_address=dask_scheduler
    )
    assert _timeless(remote) == _timeless(serial)
    assert [r.key for r in remote] == [s.key for s in specs]
    assert sorted(seen) == list(range(len(specs)))
    # and again: the deterministic task keys do not hand back stale or mixed-up results
    again = run_tasks(run_trial, specs, dask_address=dask_scheduler)
    assert _timeless(again) == _timeless(serial)


@pytest.mark.slow
def test_results_in_payload_order_and_on_result_sees_each_once(dask_scheduler: str) -> None:
    payloads = [float(x) for x in range(20)]
    seen: dict[int, float] = {}

    def record(i: int, r: float) -> None:
        assert i not in seen
        seen[i] = r

    out = run_tasks(math.sqrt, payloads, on_result=record, dask_address=dask_scheduler)
    assert out == [math.sqrt(x) for x in payloads]
    assert seen == dict(enumerate(out))
    assert run_tasks(math.sqrt, [], dask_address=dask_scheduler) == []


@pytest.mark.slow
def test_a_failing_task_raises_in_the_caller(dask_scheduler: str) -> None:
    with pytest.raises(ValueError, match="math domain error"):
        run_tasks(math.sqrt, [4.0, -1.0, 9.0], dask_address=dask_scheduler)


@pytest.mark.slow
def test_interrupt_cancels_outstanding_tasks_and_keeps_delivered_ones(dask_scheduler: str) -> None:
    delivered: list[int] = []

    def interrupt(i: int, _r: object) -> None:
        delivered.append(i)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tasks(time.sleep, [0.3] * 12, on_result=interrupt, dask_address=dask_scheduler)
    assert len(delivered) == 1
    # The scheduler forgets every task once the client cancelled them.
    deadline = time.monotonic() + 10
    while _scheduler_tasks(dask_scheduler) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _scheduler_tasks(dask_scheduler)
    assert run_tasks(math.sqrt, [1.0, 4.0], dask_address=dask_scheduler) == [1.0, 2.0]


@pytest.mark.slow
def test_a_running_scheduler_is_accepted(dask_scheduler: str) -> None:
    check_dask_address(dask_scheduler, timeout_s=5)


def test_an_unreachable_address_is_refused_quickly(closed_port: int) -> None:
    address = f"tcp://127.0.0.1:{closed_port}"
    started = time.monotonic()
    with pytest.raises(ConfigError) as info:
        check_dask_address(address, timeout_s=3)
    assert time.monotonic() - started < 3 + 2
    assert info.value.field == "dask"
    assert info.value.option == "--dask"
    assert address in info.value.message()
    assert "reachable Dask scheduler" in info.value.message()
    # run_tasks checks the address the same way before submitting anything
    with pytest.raises(ConfigError) as info:
        run_tasks(math.sqrt, [1.0], dask_address=address, dask_timeout_s=3)
    assert info.value.field == "dask"


@pytest.mark.slow
def test_a_silent_listener_is_refused_within_the_timeout() -> None:
    # Accepts the TCP connection but never speaks the Dask protocol.
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
        started = time.monotonic()
        with pytest.raises(ConfigError) as info:
            check_dask_address(address, timeout_s=1.5)
        assert time.monotonic() - started < 1.5 + 2
    assert info.value.field == "dask"
    assert "no answer within 1.5 s" in info.value.message()


@pytest.mark.parametrize(
    "address",
    [
        "",
        "127.0.0.1:8786",
        "localhost",
        "tcp://",
        "tcp://127.0.0.1",
        "tcp://127.0.0.1:0",
        "tcp://127.0.0.1:65536",
        "tcp://127.0.0.1:port",
        "http://127.0.0.1:8786",
        "inproc://127.0.0.1/1/2",
        "tcp://127.0.0.1:8786/path",
        "tcp://bad host:8786",
    ],
)
def test_a_malformed_address_is_refused_at_once(address: str) -> None:
    started = time.monotonic()
    with pytest.raises(ConfigError) as info:
        check_dask_address(address, timeout_s=3)
    assert time.monotonic() - started < 0.5
    assert info.value.field == "dask"
    assert "tcp://" in info.value.accepts


def test_missing_distributed_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import now raises ImportError
    with pytest.raises(ConfigError) as info:
        check_dask_address("tcp://127.0.0.1:8786", timeout_s=1)
    assert info.value.field == "dask"
    assert 'pip install -e ".[dask]"' in info.value.message()


@pytest.mark.slow
def test_ctrl_c_in_a_real_process_stops_promptly(dask_scheduler: str) -> None:
    import signal
    import subprocess

    code = (
        "import sys, time\n"
        "from orlcli.parallel import run_tasks\n"
        "def show(i, r):\n"
        "    print('done', i, flush=True)\n"
        "try:\n"
        f"    run_tasks(time.sleep, [0.5] * 40, on_result=show, dask_address={dask_scheduler!r})\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
        "    sys.exit(130)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().startswith("done ")  # it runs, then Ctrl-C
        proc.send_signal(signal.SIGINT)
        started = time.monotonic()
        out, err = proc.communicate(timeout=15)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert time.monotonic() - started < 5  # not the ~10 s the 40 x 0.5 s tasks would take
    assert out.strip().endswith("interrupted")

"""The Dask path of the trial executor, on the session's real ``LocalCluster`` on loopback,
and on real ``dask scheduler`` and ``dask worker`` processes that a test can kill.

Task functions come from importable modules (``orlcli`` or the standard library):
functions of this test module cannot be pickled under ``--import-mode=importlib``.
Every test here that talks to a cluster or a subprocess is ``slow``.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from typing import Any

import pytest

from orlcli.errors import ConfigError, RunError
from orlcli.experiments.doublepole import DoublePoleConfig, run_trial, trial_specs
from orlcli.parallel import check_dask_address, run_tasks

distributed = pytest.importorskip("distributed")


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
    assert remote == serial
    assert [r.key for r in remote] == [s.key for s in specs]
    assert sorted(seen) == list(range(len(specs)))
    # and again: the deterministic task keys do not hand back stale or mixed-up results
    again = run_tasks(run_trial, specs, dask_address=dask_scheduler)
    assert again == serial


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
def test_interrupt_cancels_outstanding_tasks_and_keeps_delivered_ones(dask_cluster: Any) -> None:
    dask_scheduler = dask_cluster.scheduler_address
    delivered: list[int] = []

    def interrupt(i: int, _r: object) -> None:
        delivered.append(i)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tasks(time.sleep, [0.3] * 12, on_result=interrupt, dask_address=dask_scheduler)
    assert len(delivered) == 1
    # The scheduler (in this process: the session's LocalCluster runs it here) forgets every
    # task once the client cancelled them.
    deadline = time.monotonic() + 10
    while dask_cluster.scheduler.tasks and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not dask_cluster.scheduler.tasks
    assert run_tasks(math.sqrt, [1.0, 4.0], dask_address=dask_scheduler) == [1.0, 2.0]


@pytest.mark.slow
def test_a_running_scheduler_is_accepted(dask_scheduler: str) -> None:
    check_dask_address(dask_scheduler, timeout_s=5)


def test_an_unreachable_address_is_refused(closed_port: int) -> None:
    address = f"tcp://127.0.0.1:{closed_port}"
    with pytest.raises(ConfigError) as info:
        check_dask_address(address, timeout_s=3)
    assert info.value.field == "dask"
    assert info.value.option == "--dask"
    assert address in info.value.message()
    assert "reachable Dask scheduler" in info.value.message()
    # run_tasks checks the address the same way before submitting anything
    with pytest.raises(ConfigError) as info:
        run_tasks(math.sqrt, [1.0], dask_address=address, dask_timeout_s=3)
    assert info.value.field == "dask"


@pytest.mark.slow  # a wall-clock bound: a loaded machine may miss it
def test_an_unreachable_address_is_refused_quickly(closed_port: int) -> None:
    address = f"tcp://127.0.0.1:{closed_port}"
    started = time.monotonic()
    with pytest.raises(ConfigError):
        check_dask_address(address, timeout_s=3)
    assert time.monotonic() - started < 3 + 2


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


MALFORMED = [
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
]


@pytest.mark.parametrize("address", MALFORMED)
def test_a_malformed_address_is_refused(address: str) -> None:
    with pytest.raises(ConfigError) as info:
        check_dask_address(address, timeout_s=3)
    assert info.value.field == "dask"
    assert "tcp://" in info.value.accepts


@pytest.mark.slow  # a wall-clock bound: a loaded machine may miss it
def test_a_malformed_address_is_refused_at_once() -> None:
    for address in MALFORMED:
        started = time.monotonic()
        with pytest.raises(ConfigError):
            check_dask_address(address, timeout_s=3)
        assert time.monotonic() - started < 0.5, address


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


# ----------------------------------------------------------------------------- faults


def _sweep(*extra: str, slow: bool = False) -> list[str]:
    """A quick doublepole sweep; ``slow``: trials of about a second, that never balance."""
    return [
        "doublepole",
        "--optimizer",
        "random",
        "--theta-max",
        "0.001" if slow else "10",
        "--trials",
        "12" if slow else "4",
        "--budget",
        "300000" if slow else "300",
        "--seed",
        "1",
        "--no-plots",
        "-q",
        *extra,
    ]


def _idle_cluster() -> Any:
    """A real scheduler, on loopback, that no worker joins until ``scale`` says so."""
    return distributed.LocalCluster(
        n_workers=0, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    )


#: Another cluster on this machine may hold distributed's default HTTP port: it picks another.
_BUSY_PORT = pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")


@pytest.fixture(scope="module")
def idle_scheduler() -> Iterator[str]:
    with _idle_cluster() as local:
        yield local.scheduler_address


@pytest.mark.slow
@_BUSY_PORT
def test_a_scheduler_without_workers_is_refused_after_the_worker_timeout(
    idle_scheduler: str,
) -> None:
    started = time.monotonic()
    with pytest.raises(ConfigError) as info:
        check_dask_address(idle_scheduler, timeout_s=3, worker_timeout_s=1)
    assert 1 <= time.monotonic() - started < 1 + 3
    assert info.value.field == "dask"
    assert "no workers joined it within 1 s" in info.value.message()
    # run_tasks checks the same way, instead of waiting forever for a worker
    with pytest.raises(ConfigError) as info:
        run_tasks(math.sqrt, [1.0], dask_address=idle_scheduler, dask_worker_timeout_s=1)
    assert "no workers joined it within 1 s" in info.value.message()


@pytest.mark.slow
@_BUSY_PORT
def test_dask_timeout_bounds_the_wait_for_workers_on_the_cli(
    idle_scheduler: str, runner, tmp_path
) -> None:
    from orlcli.cli.app import app

    out = tmp_path / "never"
    started = time.monotonic()
    argv = _sweep("--dask", idle_scheduler, "--dask-timeout", "1.5", "--out", str(out))
    result = runner.invoke(app, argv)
    assert time.monotonic() - started < 1.5 + 5
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert "--dask" in line
    assert idle_scheduler in line
    assert "no workers joined it within 1.5 s" in line
    assert not out.exists()


@pytest.mark.parametrize("seconds", ["0", "-1", "nan", "inf", "1e9", "soon"])
def test_a_bad_dask_timeout_exits_2(runner, tmp_path, seconds: str) -> None:
    from orlcli.cli.app import app

    out = tmp_path / "never"
    result = runner.invoke(app, _sweep("--dask-timeout", seconds, "--out", str(out)))
    assert result.exit_code == 2, result.output
    assert "--dask-timeout" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_dask_timeout_may_differ_on_resume(runner, tmp_path) -> None:
    # How long to wait for a cluster is not part of the experiment, like --workers.
    from orlcli.cli.app import app

    out = tmp_path / "run"
    result = runner.invoke(app, _sweep("--workers", "1", "--out", str(out)))
    assert result.exit_code == 0, result.output
    lines = (out / "trials.jsonl").read_text().splitlines()
    (out / "trials.jsonl").write_text("\n".join(lines[:2]) + "\n")  # one trial finished
    result = runner.invoke(
        app,
        [
            "doublepole",
            "-q",
            "--no-plots",
            "--workers",
            "1",
            "--dask-timeout",
            "5",
            "--resume",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output


@pytest.mark.slow
@_BUSY_PORT
def test_a_worker_that_joins_in_time_is_waited_for() -> None:
    with _idle_cluster() as local:
        joining = threading.Timer(0.5, local.scale, args=(1,))
        joining.start()
        try:
            check_dask_address(local.scheduler_address, timeout_s=5, worker_timeout_s=30)
        finally:
            joining.join()
        assert run_tasks(math.sqrt, [4.0], dask_address=local.scheduler_address) == [2.0]


#: A scheduler and one worker in a process of their own, so that a test can kill them.
_CLUSTER = """
import time, distributed
with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
        protocol="tcp", host="127.0.0.1", dashboard_address=None) as local:
    print(local.scheduler_address, flush=True)
    while True:
        time.sleep(1)
"""


@pytest.fixture
def doomed_scheduler() -> Iterator[tuple[str, subprocess.Popen]]:
    """The address of a scheduler in a process (group) of its own, and that process."""
    cluster = subprocess.Popen(
        [sys.executable, "-c", _CLUSTER], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        assert cluster.stdout is not None
        yield cluster.stdout.readline().strip(), cluster
    finally:
        if cluster.poll() is None:
            os.killpg(cluster.pid, signal.SIGKILL)
        cluster.wait(timeout=30)


def _kill(cluster: subprocess.Popen) -> None:
    os.killpg(cluster.pid, signal.SIGKILL)
    cluster.wait(timeout=30)


@pytest.mark.slow
def test_a_scheduler_lost_mid_run_is_a_run_error_and_distributed_stays_quiet(
    doomed_scheduler, capfd
) -> None:
    address, cluster = doomed_scheduler
    delivered: list[int] = []

    def kill_after_the_first(i: int, _r: object) -> None:
        delivered.append(i)
        if len(delivered) == 1:
            _kill(cluster)

    capfd.readouterr()
    started = time.monotonic()
    with pytest.raises(RunError) as info:
        run_tasks(time.sleep, [0.2] * 20, on_result=kill_after_the_first, dask_address=address)
    assert time.monotonic() - started < 20
    assert str(info.value).startswith(f"lost the Dask scheduler at {address} with ")
    assert str(info.value).endswith(" of 20 tasks unfinished")
    assert 1 <= len(delivered) < 20
    captured = capfd.readouterr()
    assert (captured.out, captured.err) == ("", "")  # no log lines, no tracebacks


@pytest.mark.slow
def test_a_scheduler_lost_mid_run_gives_one_line_and_exit_1(doomed_scheduler, tmp_path) -> None:
    from orltest import orl_command

    address, cluster = doomed_scheduler
    out = tmp_path / "lost"
    log = out / "trials.jsonl"
    run = subprocess.Popen(
        [*orl_command(), *_sweep("--dask", address, "--out", str(out), slow=True)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        while not (log.exists() and '"kind":"trial"' in log.read_text()):
            assert run.poll() is None, run.communicate()
            assert time.monotonic() < deadline, "no finished trial within 120 s"
            time.sleep(0.05)
        _kill(cluster)
        _, stderr = run.communicate(timeout=120)
    finally:
        run.kill()
    assert run.returncode == 1, stderr
    (line,) = stderr.strip().splitlines()
    assert line.startswith(f"orl doublepole: error: lost the Dask scheduler at {address} with ")
    assert line.endswith(f"; finished work was kept; resume with: orl doublepole --resume {out}")
    assert '"kind":"trial"' in log.read_text()  # the finished trials stay for --resume


@contextmanager
def _junk_listener(payload: bytes) -> Iterator[str]:
    """A TCP server on loopback that answers every connection with ``payload``."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    connections: list[socket.socket] = []

    def serve() -> None:
        while True:
            try:
                connection, _ = server.accept()
            except OSError:  # closed: the test is over
                return
            connections.append(connection)
            with suppress(OSError):
                connection.sendall(payload)

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for connection in connections:
            connection.close()


def _n(value: int) -> bytes:
    """One of distributed's 8-byte lengths."""
    return value.to_bytes(8, sys.byteorder)


def _message(body: bytes) -> bytes:
    return _n(len(body)) + body


JUNK = {
    "eight 0xff bytes": b"\xff" * 8,
    "an HTTP reply": b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n",
    "an SSH banner": b"SSH-2.0-OpenSSH_9.2\r\n",
    "a small length, then garbage": _message(b"\xc1" * 32),
    "a frame count of 2**60": _message(_n(2**60) + _n(1)),
    "a first frame of 2**62 bytes": _message(_n(1) + _n(2**62)),
    "msgpack that is no handshake": _message(_n(1) + _n(4) + b"\x93\x01\x02\x03"),
}


@pytest.mark.parametrize("payload", list(JUNK.values()), ids=list(JUNK))
def test_a_listener_speaking_another_protocol_is_refused(payload: bytes) -> None:
    with _junk_listener(payload) as address, pytest.raises(ConfigError) as info:
        check_dask_address(address, timeout_s=10)
    message = info.value.message()
    assert info.value.field == "dask"
    assert "not a Dask scheduler" in message
    assert "MemoryError" not in message
    assert "allocate" not in message


@pytest.mark.slow  # a wall-clock bound: a loaded machine may miss it
def test_a_listener_speaking_another_protocol_is_refused_at_once() -> None:
    for name, payload in JUNK.items():
        with _junk_listener(payload) as address:
            started = time.monotonic()
            with pytest.raises(ConfigError):
                check_dask_address(address, timeout_s=10)
            # refused on its first bytes, not at the timeout
            assert time.monotonic() - started < 3, name


@pytest.mark.slow
def test_a_listener_that_stops_mid_length_is_refused_within_the_timeout() -> None:
    with _junk_listener(b"\x00" * 4) as address, pytest.raises(ConfigError) as info:
        check_dask_address(address, timeout_s=1.5)
    assert "no answer within 1.5 s" in info.value.message()


def test_a_junk_listener_exits_2_on_the_cli(runner, tmp_path) -> None:
    from orlcli.cli.app import app

    out = tmp_path / "never"
    with _junk_listener(b"\xff" * 8) as address:
        result = runner.invoke(app, _sweep("--dask", address, "--out", str(out)))
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert "--dask" in line
    assert address in line
    assert "not a Dask scheduler" in line
    assert not out.exists()


@pytest.mark.slow
def test_a_dask_worker_is_not_a_scheduler(dask_cluster: Any) -> None:
    worker = next(iter(dask_cluster.scheduler.workers))
    with pytest.raises(ConfigError) as info:
        check_dask_address(worker, timeout_s=5)
    assert "not a Dask scheduler" in info.value.message()


# ----------------------------------------------------------------------------- lost workers


@pytest.mark.slow
@_BUSY_PORT
def test_no_worker_for_longer_than_the_timeout_is_cluster_lost() -> None:
    from orlcli.parallel import ClusterLost

    delivered: list[int] = []
    with _idle_cluster() as local:
        local.scale(1)
        local.wait_for_workers(1, timeout=30)

        def retire_after_the_first(i: int, _r: object) -> None:
            delivered.append(i)
            if len(delivered) == 1:
                local.scale(0)

        started = time.monotonic()
        with pytest.raises(ClusterLost) as info:
            run_tasks(
                time.sleep,
                [0.2] * 20,
                on_result=retire_after_the_first,
                dask_address=local.scheduler_address,
                dask_worker_timeout_s=1,
            )
        assert time.monotonic() - started < 1 + 10
    assert isinstance(info.value, RunError)
    assert isinstance(info.value, KeyboardInterrupt)
    message = str(info.value)
    assert message.startswith(
        f"no worker connected to the Dask scheduler at {local.scheduler_address} for 1 s"
    )
    assert message.endswith(" of 20 tasks unfinished")
    assert 1 <= len(delivered) < 20


def test_a_lost_cluster_is_one_line_exit_1_and_the_resume_hint(capsys) -> None:
    from orlcli.cli.app import report_interruption
    from orlcli.parallel import ClusterLost

    lost = ClusterLost("no worker connected to the Dask scheduler at tcp://127.0.0.1:1 for 4 s")
    lost.resume_command = "orl doublepole --resume runs/x"  # as the command sets it
    assert report_interruption("orl doublepole", lost) == 1
    assert capsys.readouterr().err == (
        "orl doublepole: error: no worker connected to the Dask scheduler at tcp://127.0.0.1:1 "
        "for 4 s; finished work was kept; resume with: orl doublepole --resume runs/x\n"
    )


def _dask(*argv: str, log: Any) -> subprocess.Popen:
    """``dask scheduler`` or ``dask worker`` in a process group of its own."""
    return subprocess.Popen(
        [sys.executable, "-m", "dask", *argv],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


class _RealCluster:
    """A ``dask scheduler`` process on loopback and the ``dask worker`` processes started."""

    def __init__(self, directory) -> None:
        self.directory = directory
        self.log = open(directory / "cluster.log", "ab")  # noqa: SIM115 - closed in close()
        file = directory / "scheduler.json"
        self.processes = [
            _dask(
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(file),
                log=self.log,
            )
        ]
        deadline = time.monotonic() + 60
        while not (file.exists() and file.read_text().strip().endswith("}")):
            assert self.processes[0].poll() is None, "dask scheduler ended"
            assert time.monotonic() < deadline, "no dask scheduler within 60 s"
            time.sleep(0.1)
        self.address = json.loads(file.read_text())["address"]

    def start_worker(self) -> subprocess.Popen:
        worker = _dask(
            "worker",
            self.address,
            "--nthreads",
            "1",
            "--no-nanny",
            "--no-dashboard",
            "--host",
            "127.0.0.1",
            log=self.log,
        )
        self.processes.append(worker)
        return worker

    def kill(self, process: subprocess.Popen) -> None:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)

    def close(self) -> None:
        for process in reversed(self.processes):
            if process.poll() is None:
                self.kill(process)
        self.log.close()


@pytest.fixture
def real_cluster(tmp_path) -> Iterator[_RealCluster]:
    cluster = _RealCluster(tmp_path)
    try:
        yield cluster
    finally:
        cluster.close()


@pytest.fixture(scope="module")
def local_run(tmp_path_factory) -> Any:
    """The slow sweep, uninterrupted, on local processes: what every Dask run must equal."""
    from orltest import run_orl

    out = tmp_path_factory.mktemp("local") / "run"
    result = run_orl(*_sweep("--workers", "2", "--out", str(out), slow=True))
    assert result.returncode == 0, result.stderr
    return out


def _same_outputs(out, reference) -> None:
    from orltest import load_summary

    summary = load_summary(reference)
    csvs = [name for name in summary["files"] if name.endswith(".csv")]
    assert "trials.csv" in csvs
    for name in csvs:
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    assert load_summary(out)["results"] == summary["results"]


def _start_and_lose_the_worker(cluster: _RealCluster, out, timeout: str) -> subprocess.Popen:
    """orl on the cluster's one worker; once a trial is logged, that worker is killed."""
    from orltest import orl_command

    worker = cluster.start_worker()
    check_dask_address(cluster.address, timeout_s=10, worker_timeout_s=60)  # it joined
    argv = _sweep(
        "--dask", cluster.address, "--dask-timeout", timeout, "--out", str(out), slow=True
    )
    run = subprocess.Popen(
        [*orl_command(), *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    log = out / "trials.jsonl"
    deadline = time.monotonic() + 120
    while not (log.exists() and '"kind":"trial"' in log.read_text()):
        assert run.poll() is None, run.communicate()
        assert time.monotonic() < deadline, "no finished trial within 120 s"
        time.sleep(0.05)
    cluster.kill(worker)
    return run


@pytest.mark.slow
def test_the_only_worker_lost_stops_after_the_timeout_and_resume_finishes_locally(
    real_cluster: _RealCluster, local_run, tmp_path
) -> None:
    from orltest import run_orl

    out = tmp_path / "lost"
    run = _start_and_lose_the_worker(real_cluster, out, "4")
    try:
        lost_at = time.monotonic()
        _, stderr = run.communicate(timeout=120)
        waited = time.monotonic() - lost_at
    finally:
        run.kill()
    assert run.returncode == 1, stderr
    assert 4 <= waited < 4 + 6, waited
    (line,) = stderr.strip().splitlines()
    address = real_cluster.address
    assert re.fullmatch(
        f"orl doublepole: error: no worker connected to the Dask scheduler at {re.escape(address)} "
        f"for 4 s, with [0-9]+ of 12 tasks unfinished; finished work was kept; "
        f"resume with: orl doublepole --resume {re.escape(str(out))}",
        line,
    ), line
    kept = (out / "trials.jsonl").read_text().count('"kind":"trial"')
    assert 1 <= kept < 12

    resumed = run_orl("doublepole", "--no-plots", "-q", "--workers", "2", "--resume", str(out))
    assert resumed.returncode == 0, resumed.stderr
    _same_outputs(out, local_run)


@pytest.mark.slow
def test_a_worker_that_joins_within_the_timeout_lets_the_run_finish(
    real_cluster: _RealCluster, local_run, tmp_path
) -> None:
    out = tmp_path / "rejoined"
    run = _start_and_lose_the_worker(real_cluster, out, "20")
    try:
        real_cluster.start_worker()
        _, stderr = run.communicate(timeout=180)
    finally:
        run.kill()
    assert run.returncode == 0, stderr
    assert stderr == ""
    _same_outputs(out, local_run)

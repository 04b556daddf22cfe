"""Shared fixtures (helpers that tests import live in ``orltest.py``)."""

from __future__ import annotations

import signal
import socket
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from orltest import COLLECTED
from typer.testing import CliRunner

if sys.dont_write_bytecode and sys.pycache_prefix is None:
    # With PYTHONDONTWRITEBYTECODE set, every session would compile the test modules and
    # rewrite their asserts again (seconds per process, per xdist worker). Their bytecode
    # is kept under .pytest_cache instead, outside the source tree; child processes are
    # left as the environment says.
    sys.pycache_prefix = str(Path(__file__).resolve().parents[1] / ".pytest_cache" / "pycache")
    sys.dont_write_bytecode = False


if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    # pytest-xdist's workers ignore SIGINT, and an ignored signal stays ignored in every
    # child they start: the Ctrl-C tests' subprocesses would never see their SIGINT.
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


@pytest.hookimpl(wrapper=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> object:
    """Every collected test kept for later.

    The tests collected, before ``-m`` or ``-k`` deselect any, are kept for
    ``tests/test_quick_loop.py``.
    """
    config.stash[COLLECTED] = list(items)
    return (yield)


def pytest_xdist_make_scheduler(config: pytest.Config, log: Any) -> Any:
    """``--dist loadscope``, with every test of tests/report on one worker.

    A module's tests run on one worker, so its module fixtures are made once; the report
    modules also share session fixtures (``gauss_run``: a run and its three reports).
    """
    if config.getoption("dist") != "loadscope":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class ModuleScheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            module = nodeid.split("::", 1)[0]
            return "tests/report" if module.startswith("tests/report/") else module

    return ModuleScheduling(config, log)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> object:
    """In the quick loop a command without ``--workers`` runs its trials in this process.

    A process pool costs seconds per run (every worker imports torch and loads the compiled
    kernels), and results never depend on the worker count: ``tests/test_sweep.py`` checks
    that in the quick loop; the tests marked ``slow`` keep the real default (all cores),
    among them each engine's check that its results do not depend on the worker count. A
    test that passes ``--workers`` or ``workers=`` still gets what it asks for. Patched
    around the whole test, so the module fixtures it sets up run the same way.
    """
    if item.get_closest_marker("slow") is not None:
        return (yield)
    import orlcli.parallel

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(orlcli.parallel, "default_workers", lambda: 1)
        return (yield)


@pytest.fixture(scope="session")
def dask_cluster() -> Iterator[Any]:
    """A real ``distributed.LocalCluster`` on loopback: 2 worker processes, and its scheduler
    in this process (``dask_cluster.scheduler``).

    One cluster serves the whole test session; it is shut down at the end.
    """
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as local:
        yield local


@pytest.fixture(scope="session")
def dask_scheduler(dask_cluster: Any) -> str:
    """The scheduler address of the session's ``dask_cluster``."""
    return dask_cluster.scheduler_address


@pytest.fixture
def closed_port() -> int:
    """A loopback port that nothing listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]

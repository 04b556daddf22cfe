"""Shared fixtures (helpers that tests import live in ``orltest.py``)."""

from __future__ import annotations

import socket
from collections.abc import Iterator

import pytest
from typer.testing import CliRunner


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> object:
    """In the quick loop a command without ``--workers`` runs its trials in this process.

    A process pool costs seconds per run (every worker imports torch and loads the compiled
    kernels), and results never depend on the worker count: ``tests/test_sweep.py`` checks
    that in the quick loop, and the tests marked ``slow`` check it for every engine and
    command, with the real default (all cores). A test that passes ``--workers`` or
    ``workers=`` still gets what it asks for. Patched around the whole test, so the module
    fixtures it sets up run the same way.
    """
    if item.get_closest_marker("slow") is not None:
        return (yield)
    import orlcli.parallel

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(orlcli.parallel, "default_workers", lambda: 1)
        return (yield)


@pytest.fixture(scope="session")
def dask_scheduler() -> Iterator[str]:
    """The address of a real ``distributed.LocalCluster`` on loopback: 2 worker processes.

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
        yield local.scheduler_address


@pytest.fixture
def closed_port() -> int:
    """A loopback port that nothing listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]

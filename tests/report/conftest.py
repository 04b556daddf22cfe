"""Small real runs to make reports from: a gauss run in process, a quick assignment run."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orlcli.cli.app import app


@pytest.fixture(scope="session")
def gauss_run(tmp_path_factory) -> Path:
    """``orl gauss --report`` on a tiny budget; the run directory holds the three reports."""
    out = tmp_path_factory.mktemp("report-gauss") / "gauss"
    arguments = ["gauss", "--dim", "3", "--samples", "2e3", "--seed", "5", "--report"]
    result = CliRunner().invoke(app, [*arguments, "--quiet", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="session")
def assignment_run(tmp_path_factory) -> Path:
    """``orl assignment --quick --report``: every part, its figures and the three reports."""
    from orltest import run_orl

    out = tmp_path_factory.mktemp("report-assignment") / "assignment"
    result = run_orl(
        "assignment", "--quick", "--seed", "7", "--report", "--out", str(out), timeout=900
    )
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture
def copy_of(tmp_path):
    """A copy of a run directory, for a test that edits a run's files."""

    def copy(run: Path) -> Path:
        target = tmp_path / run.name
        shutil.copytree(run, target)
        return target

    return copy


@pytest.fixture(scope="session")
def chromium() -> str:
    """The system Chromium (Debian's ``chromium`` package); the test is skipped without it."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.skip("no chromium binary on PATH (.ci/run installs Debian's chromium package)")
    return path


@pytest.fixture(scope="session")
def pdftoppm() -> str:
    """poppler's ``pdftoppm``; the test is skipped without it."""
    path = shutil.which("pdftoppm")
    if path is None:
        pytest.skip("no pdftoppm on PATH (.ci/run installs Debian's poppler-utils package)")
    return path

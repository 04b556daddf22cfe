"""Shared fixtures (helpers that tests import live in ``orltest.py``)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()

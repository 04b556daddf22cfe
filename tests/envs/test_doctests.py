"""The ``>>>`` examples in the environment modules' docstrings run, and show what they print."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import orlcli.envs

MODULES = sorted(f"orlcli.envs.{info.name}" for info in pkgutil.iter_modules(orlcli.envs.__path__))
#: Examples each module must have at least (a docstring's example must not vanish unnoticed).
LEAST_EXAMPLES = {
    "orlcli.envs.cartpole": 3,
    "orlcli.envs.doublepole": 2,
    "orlcli.envs.doublepole_env": 8,
    "orlcli.envs.riverswim": 3,
    "orlcli.envs.riverswim_env": 5,
    "orlcli.envs.sincos": 2,
}


def test_every_environment_module_is_checked() -> None:
    assert sorted(LEAST_EXAMPLES) == MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_pass(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, verbose=False, report=True)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"
    assert result.attempted >= LEAST_EXAMPLES[name]

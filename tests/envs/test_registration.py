"""``import orlcli.envs`` registers the Gymnasium environments, as Gymnasium's plugins do.

Three forms work without any other call: ``import orlcli.envs`` then ``gymnasium.make(id)``;
``gymnasium.make("orlcli.envs:" + id)``; and ``gymnasium.register_envs(orlcli.envs)``. The
explicit ``orlcli.envs.register_envs()`` still works and is idempotent. Gymnasium's checker
passes on both environments without a single warning.
"""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

import orlcli.envs
from orlcli.envs import DOUBLEPOLE_ID, RIVERSWIM_ID, register_envs
from orlcli.envs.doublepole_env import DoublePoleEnv
from orlcli.envs.riverswim_env import RiverSwimEnv

IDS = {RIVERSWIM_ID: RiverSwimEnv, DOUBLEPOLE_ID: DoublePoleEnv}


@pytest.fixture
def registry_kept() -> Iterator[dict]:
    """Gymnasium's registry; this package's specs are put back afterwards, whatever happened."""
    registry = gymnasium.registry
    saved = {env_id: registry[env_id] for env_id in IDS}
    yield registry
    for env_id, spec in saved.items():
        registry[env_id] = spec


def test_importing_the_package_registered_both() -> None:
    registry = gymnasium.registry
    assert registry[RIVERSWIM_ID].entry_point == "orlcli.envs.riverswim_env:RiverSwimEnv"
    assert registry[DOUBLEPOLE_ID].entry_point == "orlcli.envs.doublepole_env:DoublePoleEnv"
    assert registry[DOUBLEPOLE_ID].max_episode_steps == 1000
    assert registry[RIVERSWIM_ID].max_episode_steps is None


@pytest.mark.parametrize("env_id", sorted(IDS))
def test_the_three_forms_make_the_env(env_id: str) -> None:
    made = [gymnasium.make(env_id), gymnasium.make(f"orlcli.envs:{env_id}")]
    gymnasium.register_envs(orlcli.envs)
    made.append(gymnasium.make(env_id))
    for env in made:
        assert type(env.unwrapped) is IDS[env_id]
        assert env.spec.id == env_id
        env.close()


def test_register_envs_is_idempotent(registry_kept: dict) -> None:
    before = {env_id: registry_kept[env_id] for env_id in IDS}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        register_envs()
        register_envs()
    assert [str(w.message) for w in caught] == []  # no "Overriding environment"
    assert all(registry_kept[env_id] is spec for env_id, spec in before.items())


def test_register_envs_restores_a_removed_id(registry_kept: dict) -> None:
    for env_id in IDS:
        del registry_kept[env_id]
    with pytest.raises(gymnasium.error.Error):  # the namespace orl is gone with them
        gymnasium.make(RIVERSWIM_ID)
    register_envs()
    for env_id, env_type in IDS.items():
        env = gymnasium.make(env_id)
        assert type(env.unwrapped) is env_type
        env.close()


def checker_cases() -> list:
    cases = [pytest.param(DOUBLEPOLE_ID, {}, id="DoublePole")]
    for n_states in (2, 4, 7):
        for variant in ("standard", "uniform-reward"):
            for render_mode in (None, "ansi"):
                kwargs = {"n_states": n_states, "variant": variant, "render_mode": render_mode}
                cases.append(
                    pytest.param(
                        RIVERSWIM_ID, kwargs, id=f"RiverSwim-{n_states}-{variant}-{render_mode}"
                    )
                )
    return cases


@pytest.mark.parametrize(("env_id", "kwargs"), checker_cases())
def test_gymnasium_checker_passes_without_warnings(env_id: str, kwargs: dict) -> None:
    """Not one warning: finite, normalised spaces, observations inside them, seeding."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gymnasium.make(env_id, **kwargs)
        check_env(env.unwrapped)
        env.close()
    assert [str(w.message) for w in caught] == []


def run_python(code: str) -> str:
    """Run ``code`` in a fresh interpreter (a fresh registry), every warning an error."""
    out = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


MAKE_BOTH = (
    "for env_id in ('orl/RiverSwim-v0', 'orl/DoublePole-v0'):\n"
    "    env = gymnasium.make(PREFIX + env_id)\n"
    "    print(type(env.unwrapped).__name__)\n"
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "setup",
    [
        "import gymnasium\nimport orlcli.envs\nPREFIX = ''\n",
        "import orlcli.envs\nimport gymnasium\nPREFIX = ''\n",
        "import gymnasium\nassert 'orlcli.envs' not in sys.modules\nPREFIX = 'orlcli.envs:'\n",
        "import gymnasium\nimport orlcli.envs\ngymnasium.register_envs(orlcli.envs)\nPREFIX = ''\n",
        "import gymnasium\nfrom orlcli.envs import register_envs\n"
        "register_envs()\nregister_envs()\nPREFIX = ''\n",
    ],
    ids=[
        "import-then-make",
        "import-before-gymnasium",
        "module-prefix",
        "register_envs-of-module",
        "explicit-call-twice",
    ],
)
def test_each_form_works_in_a_fresh_interpreter(setup: str) -> None:
    out = run_python("import sys\n" + setup + MAKE_BOTH)
    assert out.split() == ["RiverSwimEnv", "DoublePoleEnv"]


@pytest.mark.slow
def test_registering_loads_no_environment_module() -> None:
    """The entry points are strings: ``import orlcli.envs`` imports gymnasium, not numba."""
    code = (
        "import sys, orlcli.envs\n"
        "loaded = [m for m in ('orlcli.envs.riverswim_env', 'orlcli.envs.doublepole_env',"
        " 'orlcli.envs.doublepole', 'numba') if m in sys.modules]\n"
        "print(','.join(loaded) or 'none')\n"
    )
    assert run_python(code) == "none"


@pytest.mark.slow
def test_orl_help_imports_neither_this_package_nor_gymnasium() -> None:
    code = (
        "import sys\n"
        "from orlcli.cli.app import app\n"
        "try:\n"
        "    app(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "loaded = [m for m in ('orlcli.envs', 'gymnasium') if m in sys.modules]\n"
        "print('LOADED=' + ','.join(loaded))\n"
    )
    assert run_python(code).splitlines()[-1] == "LOADED="


def test_the_docs_page_examples_run(capsys) -> None:
    """Every ``python`` block of docs/gymnasium.md runs; theta* balances all 1000 steps."""
    page = (Path(__file__).parents[2] / "docs" / "gymnasium.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", page, flags=re.DOTALL)
    assert len(blocks) == 2
    for block in blocks:
        exec(compile(block, "docs/gymnasium.md", "exec"), {})
    assert capsys.readouterr().out.split() == ["1000"]

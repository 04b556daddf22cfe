"""The quick loop (``pytest -m "not slow"``) still tests every command, engine and format.

Tests that run a whole command at a real budget, start subprocesses or process pools,
check statistics or bound the wall clock are marked ``slow``; the quick loop keeps at
least one test of each command (a tiny budget through Typer's runner), of each engine and
of each kind of file ``orl`` writes. This reads the markers of the collected tests, so it
checks the whole suite only when the whole suite was collected.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import typer
from orltest import COLLECTED

from orlcli.cli.app import app

TESTS = Path(__file__).resolve().parent

#: Each ``orl`` command and the module of its command-line tests.
COMMAND_MODULES = {
    "assignment": "cli/test_assignment_cli.py",
    "doublepole": "cli/test_doublepole_cli.py",
    "gauss": "cli/test_gauss_cli.py",
    "landscape": "cli/test_landscape_cli.py",
    "neuroevo": "cli/test_neuroevo_cli.py",
    "paper": "cli/test_paper_cli.py",
    "replay": "cli/test_replay_cli.py",  # --replay, --evaluate and --render of the commands
    "report": "report/test_report_cli.py",
    "riverswim": "cli/test_riverswim_cli.py",
    "shape": "cli/test_shape_cli.py",
}

#: Each engine (``orlcli.experiments``, and the report) and the module of its tests.
ENGINE_MODULES = {
    "assignment": "cli/test_assignment_cli.py",
    "doublepole": "experiments/test_doublepole_experiment.py",
    "gauss": "experiments/test_gauss.py",
    "landscape": "experiments/test_landscape.py",
    "neuroevo": "experiments/test_neuroevo.py",
    "paper": "experiments/test_paper.py",
    "replay": "experiments/test_replay.py",
    "report": "report/test_model.py",
    "riverswim": "experiments/test_riverswim_experiment.py",
    "shape": "experiments/test_shape.py",
}

#: Each kind of file and a quick test that writes and reads it.
FORMAT_TESTS = {
    "CSV": "cli/test_riverswim_cli.py::test_json_summary_files_and_csv",
    "summary.json": "cli/test_gauss_cli.py::test_json_summary_through_runner",
    "PNG figures": "cli/test_gauss_cli.py::test_json_summary_through_runner",
    "GIF animation": (
        "output/test_animation.py::test_short_gif_has_one_frame_per_step_and_real_time_delays"
    ),
    "MP4 animation": (
        "output/test_animation.py::test_mp4_goes_through_ffmpeg_at_the_episode_frame_rate"
    ),
    "report md, html, pdf": (
        "report/test_report_cli.py::test_report_option_writes_the_three_files_after_the_summary"
    ),
}


@pytest.fixture
def quick(request: pytest.FixtureRequest) -> set[str]:
    """The node ids (relative to tests/) of the collected tests that are not ``slow``."""
    here = request.config.invocation_params.dir
    paths = [(here / arg.split("::", 1)[0]).resolve() for arg in request.config.args]
    if not any(path == TESTS or path in TESTS.parents for path in paths):
        pytest.skip("checks the whole suite: run it with the other test modules")
    return {
        Path(item.path).resolve().relative_to(TESTS).as_posix() + "::" + item.name
        for item in request.config.stash[COLLECTED]
        if item.get_closest_marker("slow") is None
    }


def _modules(ids: set[str]) -> set[str]:
    return {node.split("::", 1)[0] for node in ids}


def test_every_command_has_a_module_of_tests() -> None:
    commands = set(typer.main.get_command(app).commands)
    assert commands <= set(COMMAND_MODULES), "a new command: name its test module here"
    for name in {*COMMAND_MODULES.values(), *ENGINE_MODULES.values()}:
        assert (TESTS / name).is_file(), name


def test_the_quick_loop_tests_every_command_and_engine(quick: set[str]) -> None:
    modules = _modules(quick)
    assert {c: m for c, m in COMMAND_MODULES.items() if m not in modules} == {}
    assert {e: m for e, m in ENGINE_MODULES.items() if m not in modules} == {}


def test_the_quick_loop_writes_every_kind_of_file(quick: set[str]) -> None:
    prefixes = {test.split("[", 1)[0] for test in quick}
    assert {kind: t for kind, t in FORMAT_TESTS.items() if t not in prefixes} == {}

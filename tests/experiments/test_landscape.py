"""The landscape engine against one-at-a-time episodes of the double-pole kernel."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from orlcli.envs.doublepole import MAX_STEPS, THETA_STAR, episode_length
from orlcli.errors import ConfigError
from orlcli.experiments.landscape import (
    PAPER_SLICES,
    LandscapeConfig,
    axis_values,
    cell_type,
    run_landscape,
    slice_thetas,
)
from orlcli.records import columns_of, row_of

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def paper_small():
    """The paper's two slices around theta* on a small odd grid."""
    return run_landscape(LandscapeConfig(grid=15))


def test_defaults_are_the_papers_slices_around_theta_star() -> None:
    config = LandscapeConfig()
    assert config.center == THETA_STAR
    assert config.slices == PAPER_SLICES == ((2, 6), (2, 5))
    assert config.max_steps == MAX_STEPS == 1000
    assert config.grid % 2 == 1  # so the center is a grid cell
    assert config.episodes == 2 * config.grid**2


def test_grid_values_equal_one_at_a_time_episodes(paper_small) -> None:
    center = np.array(THETA_STAR)
    rng = np.random.default_rng(0)
    for piece in paper_small.slices:
        g = piece.a.size
        for p, q in rng.integers(0, g, size=(12, 2)):
            theta = center.copy()
            theta[piece.i - 1] = piece.a[p]
            theta[piece.j - 1] = piece.b[q]
            assert piece.steps[p, q] == episode_length(theta), (piece.i, piece.j, p, q)


def test_center_cell_is_theta_star_and_balances_1000(paper_small) -> None:
    for piece in paper_small.slices:
        mid = piece.a.size // 2
        assert piece.a[mid] == THETA_STAR[piece.i - 1]  # bit for bit, not approximately
        assert piece.b[mid] == THETA_STAR[piece.j - 1]
        assert piece.center_steps == 1000
        assert piece.center_cell == 1000 == piece.steps[mid, mid]
        assert piece.summary(1000)["center_cell"] == 1000


@pytest.mark.parametrize("grid", [3, 5, 11, 101, 201, 707])
@pytest.mark.parametrize("span", [1e-9, 0.1, 5.0, 7.3, 50.0])
def test_odd_grids_put_the_center_exactly_on_the_middle_cell(grid: int, span: float) -> None:
    for value in THETA_STAR:
        axis = axis_values(value, span, grid)
        assert axis[grid // 2] == value
        assert axis[0] == pytest.approx(value - span)
        assert axis[-1] == pytest.approx(value + span)
        assert np.all(np.diff(axis) > 0)


def test_center_cell_equals_the_centers_fitness_elsewhere() -> None:
    center = (1.0, -2.0, -5.0, -10.0, 3.0, 1.5)
    result = run_landscape(LandscapeConfig(center=center, slices=((1, 4),), span=(1, 2), grid=9))
    piece = result.slices[0]
    assert piece.center_steps == episode_length(np.array(center))
    assert piece.center_cell == piece.center_steps
    assert result.results()["center_is_theta_star"] is False


def test_even_grid_has_no_center_cell() -> None:
    piece = run_landscape(LandscapeConfig(slices=((2, 6),), grid=4)).slices[0]
    assert piece.center_cell is None
    assert piece.center_steps == 1000
    assert THETA_STAR[1] not in piece.a


def test_slices_vary_only_the_chosen_coordinates() -> None:
    center = np.array(THETA_STAR)
    a = axis_values(center[2], 1.0, 5)
    b = axis_values(center[5], 2.0, 7)
    thetas = slice_thetas(center, 3, 6, a, b)
    assert thetas.shape == (35, 6)
    for k in (0, 1, 3, 4):
        assert np.all(thetas[:, k] == center[k])
    assert np.array_equal(thetas[:, 2], np.repeat(a, 7))
    assert np.array_equal(thetas[:, 5], np.tile(b, 5))
    # row p * G_b + q holds (a[p], b[q])
    assert thetas[2 * 7 + 4, 2] == a[2]
    assert thetas[2 * 7 + 4, 5] == b[4]


def test_spans_per_axis_and_slice_order() -> None:
    result = run_landscape(LandscapeConfig(slices=((5, 2), (1, 3)), span=(0.5, 3.0), grid=5))
    assert [(s.i, s.j) for s in result.slices] == [(5, 2), (1, 3)]
    first = result.slices[0]
    assert first.a[0] == pytest.approx(THETA_STAR[4] - 0.5)
    assert first.b[-1] == pytest.approx(THETA_STAR[1] + 3.0)


def test_summary_numbers_match_the_grid(paper_small) -> None:
    for piece in paper_small.slices:
        s = piece.summary(1000)
        steps = piece.steps
        assert s["cells"] == steps.size == 15 * 15
        assert s["successes"] == int(np.sum(steps == 1000))
        assert s["success_fraction"] == pytest.approx(s["successes"] / steps.size)
        assert s["distinct_values"] == len(set(steps.ravel().tolist()))
        values, counts = np.unique(steps, return_counts=True)
        assert s["largest_plateau_fraction"] == pytest.approx(counts.max() / steps.size)
        assert s["largest_plateau_steps"] == values[np.argmax(counts)]
        assert 1 <= s["min_steps"] <= s["median_steps"] <= s["max_steps"] <= 1000
        assert 0.0 <= s["neighbour_change_fraction"] <= 1.0


def test_neighbour_change_fraction_of_a_known_grid() -> None:
    from orlcli.experiments.landscape import SliceResult

    steps = np.array([[1, 1, 2], [1, 1, 2], [3, 3, 3]])
    axis = np.arange(3.0)
    piece = SliceResult(1, 2, axis, axis, steps, 5, 1)
    # along axis 0: rows 0->1 no change, rows 1->2 three changes; along axis 1: 1+1+0
    assert piece.summary(1000)["neighbour_change_fraction"] == pytest.approx(5 / 12)


def test_max_steps_caps_the_counts() -> None:
    result = run_landscape(LandscapeConfig(slices=((2, 5),), grid=7, max_steps=50))
    piece = result.slices[0]
    assert piece.steps.max() <= 50
    assert piece.center_steps == 50
    full = run_landscape(LandscapeConfig(slices=((2, 5),), grid=7))
    assert np.array_equal(piece.steps, np.minimum(full.slices[0].steps, 50))


def test_deterministic_and_csv_rows(paper_small) -> None:
    again = run_landscape(LandscapeConfig(grid=15))
    for one, two in zip(paper_small.slices, again.slices, strict=True):
        assert np.array_equal(one.steps, two.steps)
        assert one.cells() == two.cells()
    piece = paper_small.slices[0]
    rows = [row_of(cell) for cell in piece.cells()]
    assert len(rows) == 15 * 15
    assert rows[3 * 15 + 7] == (float(piece.a[3]), float(piece.b[7]), int(piece.steps[3, 7]))
    assert all(type(r[0]) is float and type(r[1]) is float and type(r[2]) is int for r in rows)


def test_one_table_per_slice_with_its_own_columns(paper_small) -> None:
    tables = paper_small.tables()
    assert [t.file for t in tables] == ["landscape_2_6.csv", "landscape_2_5.csv"]
    assert [t.header for t in tables] == [
        ("theta_2", "theta_6", "steps"),
        ("theta_2", "theta_5", "steps"),
    ]
    assert columns_of(cell_type(3, 1)) == ("theta_3", "theta_1", "steps")
    assert cell_type(2, 6) is cell_type(2, 6) is tables[0].record_type
    assert list(tables[1].rows()) == [row_of(c) for c in paper_small.slices[1].cells()]


class _Recorder:
    """A ``Progress`` that remembers what the engine reported."""

    def __init__(self) -> None:
        self.phases: list[tuple[str, int]] = []
        self.advanced: list[int] = []

    def start(self, description: str, total: int) -> None:
        self.phases.append((description, total))

    def advance(self, n: int = 1) -> None:
        self.advanced.append(n)

    def note(self, text: str) -> None:
        pass


def test_progress_counts_every_episode() -> None:
    progress = _Recorder()
    run_landscape(LandscapeConfig(grid=9), progress=progress)
    assert progress.phases == [("2 slices of 9x9 episodes", 2 * 81)]
    assert sum(progress.advanced) == 2 * 81


def test_from_python_snippet_of_the_docs_writes_the_clis_csvs(
    runner, tmp_path: Path, monkeypatch
) -> None:
    from orlcli.cli.app import app

    page = (ROOT / "docs" / "landscape.md").read_text()
    section = page[page.index("## From Python") :]
    snippet = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    exec(compile(snippet, "docs/landscape.md", "exec"), {})
    out = tmp_path / "cli"
    done = runner.invoke(app, ["landscape", "--grid", "21", "--no-plots", "-q", "--out", str(out)])
    assert done.exit_code == 0, done.output
    ours = tmp_path / "runs" / "landscape-py"
    written = sorted(p.name for p in ours.iterdir())
    assert written == ["landscape_2_5.csv", "landscape_2_6.csv"]
    for name in written:
        assert (ours / name).read_bytes() == (out / name).read_bytes()


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"center": (1.0, 2.0)}, "center"),
        ({"center": (0.0, 0.0, 0.0, 0.0, 0.0, float("nan"))}, "center"),
        ({"slices": ()}, "slice"),
        ({"slices": ((0, 6),)}, "slice"),
        ({"slices": ((2, 7),)}, "slice"),
        ({"slices": ((3, 3),)}, "slice"),
        ({"slices": ((2, 6), (2, 6))}, "slice"),
        ({"slices": ((2, 6, 1),)}, "slice"),
        ({"span": (0.0, 1.0)}, "span"),
        ({"span": (1.0, -1.0)}, "span"),
        ({"span": (float("inf"), 1.0)}, "span"),
        ({"grid": 1}, "grid"),
        ({"grid": 708}, "grid"),  # 708^2 x 2 slices > 1e6
        ({"grid": 1001, "slices": ((2, 6),)}, "grid"),
        ({"grid": 5.0}, "grid"),
        ({"max_steps": 0}, "max_steps"),
    ],
)
def test_bad_config_raises_config_error(fields: dict, name: str) -> None:
    with pytest.raises(ConfigError) as caught:
        LandscapeConfig(**fields)
    assert caught.value.field == name


def test_largest_grids_are_accepted() -> None:
    assert LandscapeConfig(grid=707).episodes <= 1_000_000
    assert LandscapeConfig(grid=1000, slices=((2, 6),)).episodes == 1_000_000

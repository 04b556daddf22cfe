"""The `orl riverswim` engine: config validation, the recording grid, parallel determinism,
and the part (iii) comparison."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from orltest import MemoryLog

from orlcli.errors import ConfigError
from orlcli.experiments.riverswim import (
    MetricPoint,
    RecordSpec,
    RiverSwimConfig,
    RunRecord,
    compare,
    parse_record,
    run_riverswim,
    run_specs,
    run_trial,
)
from orlcli.records import from_json, to_json


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("states", 1),
        ("states", 0),
        ("gamma", 0.0),
        ("gamma", 1.0),
        ("gamma", -0.5),
        ("epsilon", -0.01),
        ("epsilon", 1.01),
        ("alpha", -0.1),
        ("alpha", float("inf")),
        ("horizon", 0),
        ("runs", 0),
        ("seed", -1),
        ("seed", 2**32),
        ("seed", 1.5),
        ("variants", ("standard", "muddy")),
        ("variants", ()),
        ("variants", ("standard", "standard")),
        ("record", "log:1"),
        # upper bounds (memory, time, numerics) and non-finite values
        ("states", 1001),
        ("states", 10**9),
        ("gamma", 0.9999999),
        ("gamma", 1.0 - 1e-16),  # I - gamma P singular in floating point (was ZeroDivisionError)
        ("gamma", float("nan")),
        ("epsilon", float("nan")),
        ("alpha", float("nan")),
        ("alpha", 1.0000001e9),
        ("alpha", 1e308),  # alpha * S overflowed to inf: P^ rows of zeros
        ("horizon", 10**9 + 1),
        ("horizon", 10**30),  # was OverflowError
        ("runs", 10_001),
        ("runs", 10**12),  # used to hang spawning seed sequences
        ("record", "every:1000000001"),
        ("record", "log:1000001"),
    ],
)
def test_config_refuses_bad_values_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ConfigError) as info:
        RiverSwimConfig(**{field: value})
    assert info.value.field == {"variants": "variant"}.get(field, field)


def test_config_accepts_the_edges() -> None:
    RiverSwimConfig(states=2, gamma=1e-6, epsilon=0.0, alpha=0.0, horizon=1)
    RiverSwimConfig(epsilon=1.0, gamma=0.999999, variants=("uniform-reward", "standard"))
    RiverSwimConfig(states=1000, alpha=1e9, horizon=10**9, runs=2000, seed=2**32 - 1)
    RiverSwimConfig(runs=10_000, record="log:500,every:1e9", horizon=10**9)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        # summary.json keeps each run's S x 2 visit counts: runs x variants x S <= 2e6
        ({"states": 1000, "runs": 2001}, "runs"),
        ({"states": 1000, "runs": 1001, "variants": ("standard", "uniform-reward")}, "runs"),
        # recorded times over all runs (rows of metrics.csv) <= 1e7
        ({"record": "log:100000", "runs": 100}, "record"),
        ({"record": "every:1000", "horizon": 10**9, "runs": 1}, "record"),  # 1e6 + 1 per run
        ({"record": "every:10000", "horizon": 10**9, "runs": 100}, "record"),
    ],
)
def test_config_bounds_what_all_runs_together_keep(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        RiverSwimConfig(**kwargs)
    assert info.value.field == field
    RiverSwimConfig(**{**kwargs, "runs": 1, "horizon": 10**6})  # fewer runs/steps: fine


@pytest.mark.parametrize(
    ("text", "log", "every"),
    [
        ("log:200", 200, None),
        ("every:1000", None, 1000),
        ("log:50,every:1e4", 50, 10_000),
        (" every:10 , LOG:3 ", 3, 10),
    ],
)
def test_record_syntax(text: str, log, every) -> None:
    assert parse_record(text) == RecordSpec(log=log, every=every)


@pytest.mark.parametrize(
    "text",
    [
        "",
        "log",
        "log:",
        "log:1",
        "log:x",
        "every:0",
        "every:1.5",
        "steps:3",
        "log:2,log:3",
        "log:3;",
    ],
)
def test_record_syntax_errors(text: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_record(text)
    assert info.value.option == "--record"
    assert "log:N" in info.value.message()


def test_record_grid() -> None:
    spec = parse_record("log:5,every:300")
    assert spec.times(1000).tolist() == [1, 6, 32, 178, 300, 600, 900, 1000]
    assert RecordSpec(log=200).times(1_000_000)[[0, -1]].tolist() == [1, 1_000_000]
    assert RecordSpec(log=200).times(3).tolist() == [1, 2, 3]
    assert RecordSpec(log=None, every=7).times(20).tolist() == [7, 14, 20]
    # the grid, not the horizon, sets the size
    assert RecordSpec(log=200).times(10**9).size <= 201
    with pytest.raises(ConfigError, match="record"):
        RiverSwimConfig(horizon=10**9, record="every:10")


def small(**changes) -> RiverSwimConfig:
    base = RiverSwimConfig(
        horizon=3_000, runs=3, record="log:30,every:1000", variants=("standard", "uniform-reward")
    )
    return dataclasses.replace(base, **changes)


@pytest.mark.slow
def test_results_do_not_depend_on_the_number_of_workers() -> None:
    one = run_riverswim(small(seed=12), workers=1)
    two = run_riverswim(small(seed=12), workers=2)
    assert one.results() == two.results()
    assert one.metric_points() == two.metric_points()


def test_a_variant_is_the_same_alone_or_beside_the_other() -> None:
    both = run_riverswim(small(seed=5))
    alone = run_riverswim(small(variants=("uniform-reward",), seed=5))
    np.testing.assert_array_equal(
        both.variants["uniform-reward"].q_error, alone.variants["uniform-reward"].q_error
    )
    assert alone.comparison is None
    other = run_riverswim(small(variants=("uniform-reward",), seed=6))
    assert not np.array_equal(
        other.variants["uniform-reward"].q_error, alone.variants["uniform-reward"].q_error
    )


def test_results_layout() -> None:
    result = run_riverswim(small(seed=1))
    res = result.results()
    assert len(res["q_star"]) == 4
    assert all(len(row) == 2 for row in res["q_star"])
    assert res["optimal_policy"] == ["right"] * 4
    assert res["recording"]["spec"] == "log:30,every:1000"
    assert res["recording"]["times"] == result.times.tolist()
    assert res["recording"]["times"][-1] == 3_000
    for name in ("standard", "uniform-reward"):
        v = res["variants"][name]
        assert set(v["final"]) == {"q_error", "policy_diff", "return_loss"}
        arr = result.variants[name]
        assert v["final"]["q_error"] == pytest.approx(arr.q_error[:, -1].mean())
        assert len(v["runs"]) == 3
        assert v["settle_time"]["n_runs"] == 3
    comparison = res["comparison"]
    assert comparison["variants"] == ["standard", "uniform-reward"]
    assert [r["metric"] for r in comparison["rows"]] == [
        "final q_error",
        "final policy_diff",
        "final return_loss",
        "settle time",
    ]
    assert all(r["statement"] for r in comparison["rows"])
    assert comparison["statement"]
    rows = result.metric_points()
    assert len(rows) == 2 * 3 * result.times.size
    assert (rows[0].variant, rows[0].run, rows[0].t) == ("standard", 0, 1)
    (table,) = result.tables()
    assert table.file == "metrics.csv"
    assert table.record_type is MetricPoint
    assert table.header == ("variant", "run", "t", "q_error", "policy_diff", "return_loss")
    assert res["solver"]["error_bound"] < 1e-9


def test_comparison_wording() -> None:
    rng = np.random.default_rng(0)
    same = compare("x", np.zeros(10), np.zeros(10), ("standard", "uniform-reward"))
    assert not same["meaningful"]
    assert "identical in every run" in same["statement"]
    far = compare("x", rng.normal(0, 1, 10), rng.normal(5, 1, 10), ("standard", "uniform-reward"))
    assert far["meaningful"]
    assert far["welch_p"] < 1e-4
    assert far["mann_whitney_p"] < 1e-3
    assert "statistically meaningful" in far["statement"]
    lo, hi = far["difference_ci95"]
    assert lo < far["difference"] < hi
    assert lo > 0
    near = compare("x", rng.normal(0, 1, 10), rng.normal(0.1, 1, 10), ("a", "b"))
    assert not near["meaningful"]
    assert "no meaningful difference" in near["statement"]
    assert "n = 10" in near["statement"]
    assert near["statement"].startswith("x, mean over runs: b - a = ")  # a difference of means
    single = compare("x", np.array([1.0]), np.array([2.0]), ("a", "b"))
    assert single["welch_p"] is None
    assert "too few runs" in single["statement"]


def test_a_run_record_survives_the_trial_log_exactly() -> None:
    """A resumed sweep decodes its finished runs from JSON: every number and dtype comes back."""
    spec = run_specs(small(states=5, seed=3))[4]
    assert spec.key == "uniform-reward-1"
    record = run_trial(spec)
    back = from_json(RunRecord, json.loads(json.dumps(to_json(record))))
    for name in ("q_error", "policy_diff", "return_loss", "visits"):
        original, decoded = getattr(record, name), getattr(back, name)
        assert decoded.dtype == original.dtype, name
        assert decoded.shape == original.shape, name
        assert decoded.tobytes() == original.tobytes(), name
    assert to_json(back) == to_json(record)
    assert (back.variant, back.run, back.settle_time) == (
        record.variant,
        record.run,
        record.settle_time,
    )


def test_a_resumed_sweep_runs_only_the_missing_runs_and_gives_the_same_result() -> None:
    config = small(seed=8)
    full = MemoryLog()
    whole = run_riverswim(config, log=full)
    assert sorted(full.appended) == sorted(s.key for s in run_specs(config))
    kept = {key: full.appended[key] for key in ("standard-0", "uniform-reward-2")}
    partial = MemoryLog(kept)
    resumed = run_riverswim(config, log=partial)
    assert sorted(partial.appended) == sorted(set(full.appended) - set(kept))
    assert resumed.results() == whole.results()
    assert resumed.metric_points() == whole.metric_points()


def test_the_docs_from_python_snippet(tmp_path, monkeypatch) -> None:
    """docs/riverswim.md "From Python", run as written (in a scratch directory)."""
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / "docs" / "riverswim.md").read_text()
    section = page.split("## From Python", 1)[1].split("\n## ", 1)[0]
    blocks = [part.split("```", 1)[0] for part in section.split("```python\n")[1:]]
    assert len([line for line in blocks[0].splitlines() if line.strip()]) == 3  # three lines
    code = "".join(blocks)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/riverswim.md", "exec"), {})
    assert (
        (tmp_path / "out" / "metrics.csv")
        .read_text()
        .startswith("variant,run,t,q_error,policy_diff,return_loss\n")
    )


def test_figures_are_one_figure_object_per_metric() -> None:
    from matplotlib.figure import Figure

    from orlcli.output.figures_riverswim import figures

    result = run_riverswim(small(horizon=500, runs=2, record="log:10", seed=2))
    made = figures(result)
    assert [name for name, _ in made] == ["q_error.png", "policy_diff.png", "return_loss.png"]
    for _, figure in made:
        assert isinstance(figure, Figure)
        (ax,) = figure.axes
        assert ax.get_xscale() == "log"
        assert len(ax.get_legend().get_texts()) == 2

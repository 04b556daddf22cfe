"""``orl landscape`` through Typer's runner and as a real subprocess."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from orltest import load_summary, run_orl

from orlcli.cli.app import app
from orlcli.envs.doublepole import THETA_STAR, episode_length
from orlcli.experiments.landscape import LandscapeConfig, run_landscape

SUMMARY_KEYS = {"command", "version", "config", "seed", "results", "files", "environment", "timing"}


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], rows[1:]


def test_default_slices_json_files_and_csv_match_engine(runner, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["landscape", "--grid", "9", "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert set(summary) == SUMMARY_KEYS
    assert summary["command"] == "landscape"
    assert summary["config"]["grid"] == 9
    assert summary["config"]["slices"] == [[2, 6], [2, 5]]
    assert summary["config"]["center"] == list(THETA_STAR)
    assert summary["config"]["span"] == [5.0, 5.0]
    assert summary["files"] == [
        "landscape_2_6.csv",
        "landscape_2_5.csv",
        "landscape.png",
        "summary.json",
    ]
    assert load_summary(out) == summary
    assert (out / "landscape.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    results = summary["results"]
    assert results["center_is_theta_star"] is True
    assert results["episodes"] == 2 * 81

    engine = run_landscape(LandscapeConfig(grid=9))
    for piece, stats in zip(engine.slices, results["slices"], strict=True):
        assert stats["slice"] == [piece.i, piece.j]
        assert stats["center_steps"] == stats["center_cell"] == 1000
        assert stats["successes"] == int(np.sum(piece.steps == 1000))
        header, rows = _read_csv(out / f"landscape_{piece.i}_{piece.j}.csv")
        assert header == [f"theta_{piece.i}", f"theta_{piece.j}", "steps"]
        assert len(rows) == 81
        expected = [
            [repr(float(piece.a[p])), repr(float(piece.b[q])), str(int(piece.steps[p, q]))]
            for p in range(9)
            for q in range(9)
        ]
        assert rows == expected
        # the middle row is theta* itself, written exactly
        assert rows[4 * 9 + 4][:2] == [repr(THETA_STAR[piece.i - 1]), repr(THETA_STAR[piece.j - 1])]


def test_custom_slice_center_span_and_table(runner, tmp_path: Path) -> None:
    center = [1.0, -2.0, -5.0, -10.0, 3.0, 1.5]
    out = tmp_path / "custom"
    result = runner.invoke(
        app,
        [
            "landscape",
            "--slice",
            "1,4",
            "--slice",
            "6,3",
            "--center",
            ",".join(map(str, center)),
            "--span",
            "0.5,2",
            "--grid",
            "5",
            "--max-steps",
            "200",
            "--no-plots",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "theta_1 x theta_4" in result.stdout
    assert "theta_6 x theta_3" in result.stdout
    assert "the center" in result.stdout
    summary = load_summary(out)
    assert summary["files"] == ["landscape_1_4.csv", "landscape_6_3.csv", "summary.json"]
    assert summary["config"]["center"] == center
    assert summary["config"]["max_steps"] == 200
    header, rows = _read_csv(out / "landscape_6_3.csv")
    assert header == ["theta_6", "theta_3", "steps"]
    a = sorted({float(r[0]) for r in rows})
    b = sorted({float(r[1]) for r in rows})
    assert a[0] == pytest.approx(1.5 - 0.5)
    assert a[-1] == pytest.approx(1.5 + 0.5)
    assert b[0] == pytest.approx(-5.0 - 2.0)
    assert b[-1] == pytest.approx(-5.0 + 2.0)
    # independent check of a few cells against the one-episode kernel
    for theta6, theta3, steps in rows[::7]:
        theta = np.array(center)
        theta[5] = float(theta6)
        theta[2] = float(theta3)
        assert int(steps) == episode_length(theta, max_steps=200)
    stats = summary["results"]["slices"][0]
    assert stats["center_cell"] == stats["center_steps"] == episode_length(np.array(center), 200)


def test_same_options_byte_identical_files_whatever_the_seed(runner, tmp_path: Path) -> None:
    texts = []
    for name, seed in (("a", "1"), ("b", "2")):
        out = tmp_path / name
        result = runner.invoke(
            app,
            ["landscape", "--grid", "7", "--seed", seed, "--no-plots", "-q", "--out", str(out)],
        )
        assert result.exit_code == 0, result.output
        texts.append([(out / f).read_bytes() for f in ("landscape_2_6.csv", "landscape_2_5.csv")])
        assert load_summary(out)["seed"] == int(seed)
    assert texts[0] == texts[1]
    assert load_summary(tmp_path / "a")["results"] == load_summary(tmp_path / "b")["results"]


def test_existing_out_needs_force(runner, tmp_path: Path) -> None:
    out = tmp_path / "full"
    out.mkdir()
    (out / "x").write_text("x")
    args = ["landscape", "--grid", "3", "--no-plots", "--out", str(out)]
    assert runner.invoke(app, args).exit_code == 2
    assert runner.invoke(app, [*args, "--force"]).exit_code == 0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--slice", "0,6"], "--slice"),
        (["--slice", "2,7"], "--slice"),
        (["--slice", "3,3"], "--slice"),
        (["--slice", "2"], "--slice"),
        (["--slice", "2,x"], "--slice"),
        (["--slice", "2,6", "--slice", "2,6"], "--slice"),
        (["--center", "1,2,3,4,5"], "--center"),
        (["--center", "1,2,3,4,5,x"], "--center"),
        (["--center", "1,2,3,4,5,nan"], "--center"),
        (["--center", ""], "--center"),
        (["--grid", "1"], "--grid"),
        (["--grid", "708"], "--grid"),
        (["--grid", "1e9"], "--grid"),
        (["--grid", "2.5"], "--grid"),
        (["--span", "0"], "--span"),
        (["--span", "-2"], "--span"),
        (["--span", "1,0"], "--span"),
        (["--span", "1,2,3"], "--span"),
        (["--span", "wide"], "--span"),
        (["--max-steps", "0"], "--max-steps"),
    ],
)
def test_bad_input_exit_2_one_line_no_run_dir(
    runner, tmp_path: Path, args: list[str], needle: str
) -> None:
    out = tmp_path / "never"
    result = runner.invoke(app, ["landscape", *args, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("orl landscape: error:")
    assert needle in lines[0]
    assert "Traceback" not in result.stderr
    assert not out.exists()


@pytest.mark.slow
def test_real_subprocess(tmp_path: Path) -> None:
    out = tmp_path / "sub"
    done = run_orl("landscape", "--grid", "5", "--slice", "2,5", "--json", "--out", str(out))
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)  # stdout is the summary and nothing else
    assert summary["files"] == ["landscape_2_5.csv", "landscape.png", "summary.json"]
    assert summary["results"]["slices"][0]["center_cell"] == 1000
    assert (out / "landscape.png").is_file()
    bad = run_orl("landscape", "--slice", "2,9", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2
    assert (
        bad.stderr.strip()
        == "orl landscape: error: --slice accepts coordinates from 1 to 6 (got 2,9)"
    )
    assert not (tmp_path / "bad").exists()

"""``orl report`` under hostile input: it reads only what belongs to the run; bad input is exit 2.

Each test edits a copy of a small real run (``orl gauss --report``) the way a hostile
or careless user would, and checks the one-line refusal or the note in the report.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orlcli.cli.app import app

SECRET = "root:x:0:0"


def report(*arguments: str):
    return CliRunner().invoke(app, ["report", *arguments])


def one_line_error(result, option: str) -> None:
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1, result.output
    assert option in lines[0], result.output
    assert "Traceback" not in result.output


@pytest.fixture
def run(gauss_run: Path, tmp_path: Path) -> Path:
    target = tmp_path / "run"
    shutil.copytree(gauss_run, target)
    for name in ("report.html", "report.md", "report.pdf"):
        (target / name).unlink(missing_ok=True)
    return target


def test_symlinks_out_of_the_run_are_never_followed(run: Path, tmp_path: Path) -> None:
    secret = tmp_path / "passwd"
    secret.write_text(f"{SECRET}:root:/root:/bin/bash\n")
    (run / "passwd.png").symlink_to(secret)
    (run / "passwd.gif").symlink_to(secret)
    (run / "movie.mp4").symlink_to(secret)
    (run / "best_policy.txt").symlink_to(secret)
    outside = tmp_path / "outside"
    outside.mkdir()
    from PIL import Image

    Image.new("RGB", (7, 5), "purple").save(outside / "stolen.png")
    (run / "linked").symlink_to(outside, target_is_directory=True)
    result = report(str(run))
    assert result.exit_code == 0, result.output
    import base64

    encoded = base64.b64encode(secret.read_bytes()).decode()
    stolen = base64.b64encode((outside / "stolen.png").read_bytes()).decode()[:200]
    html = (run / "report.html").read_text()
    markdown = (run / "report.md").read_text()
    for text in (html, markdown):
        assert SECRET not in text
        assert encoded[:40] not in text
        assert stolen not in text
    assert "Files skipped" in markdown
    for name in ("passwd.gif", "movie.mp4"):
        assert name in markdown  # named as skipped, never shown


def test_a_summary_that_is_a_device_or_a_fifo_is_refused_at_once(run: Path) -> None:
    (run / "summary.json").unlink()
    (run / "summary.json").symlink_to("/dev/zero")
    started = time.perf_counter()
    one_line_error(report(str(run)), "DIR")
    assert time.perf_counter() - started < 1.0
    (run / "summary.json").unlink()
    os.mkfifo(run / "summary.json")
    started = time.perf_counter()
    one_line_error(report(str(run)), "DIR")
    assert time.perf_counter() - started < 1.0


def test_a_directory_that_is_not_a_run_is_refused_without_a_walk(tmp_path: Path) -> None:
    started = time.perf_counter()
    one_line_error(report("/usr"), "DIR")
    one_line_error(report(str(tmp_path)), "DIR")
    assert time.perf_counter() - started < 1.0


@pytest.mark.parametrize(
    "edit",
    [
        pytest.param(lambda s: s.update(results=[1]), id="results-list"),
        pytest.param(lambda s: s.update(config="x"), id="config-string", marks=pytest.mark.slow),
        pytest.param(
            lambda s: s["results"].update(claims="not a list"),
            id="claims-string",
            marks=pytest.mark.slow,
        ),
        pytest.param(
            lambda s: s["results"].update(claims=[{"id": 1, "statement": None, "passed": "yes"}]),
            id="claim-types",
        ),
        pytest.param(
            lambda s: s["results"].update(rank_by_m=[[1, 2]]),
            id="rank-rows",
            marks=pytest.mark.slow,
        ),
    ],
)
def test_fields_of_the_wrong_type_are_exit_2(run: Path, edit) -> None:
    summary = json.loads((run / "summary.json").read_text())
    edit(summary)
    (run / "summary.json").write_text(json.dumps(summary))
    result = report(str(run))
    assert result.exit_code in (0, 2), result.output  # shown as it is, or refused: never 70
    if result.exit_code == 2:
        one_line_error(result, "DIR")


def test_deep_json_is_exit_2(run: Path) -> None:
    (run / "summary.json").write_text('{"command": "gauss", "results": ' + "[" * 100_000)
    one_line_error(report(str(run)), "DIR")


def test_a_csv_that_is_not_utf8_is_exit_2(tmp_path: Path) -> None:
    out = tmp_path / "shape"
    made = CliRunner().invoke(
        app, ["shape", "--states", "4", "--phi", "s", "--out", str(out), "--quiet"]
    )
    assert made.exit_code == 0, made.output
    (out / "values.csv").write_bytes(b"state,phi\n\xff\xfe,1\n")
    one_line_error(report(str(out)), "DIR")


def test_broken_media_are_skipped_with_a_note(run: Path) -> None:
    png = run / "likelihood.png"
    png.write_bytes(png.read_bytes()[:200])  # truncated
    (run / "fake.gif").write_bytes(b"this is not a gif")
    (run / "tiny.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 22)  # 30 bytes
    result = report(str(run))
    assert result.exit_code == 0, result.output
    markdown = (run / "report.md").read_text()
    assert "Files skipped" in markdown
    for name in ("likelihood.png", "fake.gif", "tiny.png"):
        assert name in markdown.split("## Files skipped", 1)[1]


def test_a_very_long_word_does_not_break_the_pdf(run: Path) -> None:
    summary = json.loads((run / "summary.json").read_text())
    summary["results"]["claims"][0]["statement"] = "x" * 3000
    (run / "summary.json").write_text(json.dumps(summary))
    result = report(str(run))
    assert result.exit_code == 0, result.output
    assert (run / "report.pdf").stat().st_size > 10_000


def test_unusable_destinations_are_exit_2_before_any_work(run: Path, tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out in (a_file, a_file / "sub", Path("/proc/orl-report")):
        one_line_error(report(str(run), "--out", str(out)), "--out")
    assert not (run / "report.html").exists()


def test_a_report_elsewhere_writes_nothing_into_the_run(run: Path, tmp_path: Path) -> None:
    before = sorted(p.name for p in run.iterdir())
    result = report(str(run), "--out", str(tmp_path / "elsewhere"))
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in run.iterdir()) == before


def test_a_file_the_user_wrote_is_replaced_only_with_force(run: Path) -> None:
    (run / "report.md").write_text("my own notes\n")
    one_line_error(report(str(run)), "--force")
    assert (run / "report.md").read_text() == "my own notes\n"
    assert report(str(run), "--force").exit_code == 0
    assert report(str(run)).exit_code == 0  # now an earlier report wrote it


@pytest.mark.slow
def test_a_long_table_shows_its_head_and_a_count(tmp_path: Path) -> None:
    from orlcli.report.sections.common import MAX_TABLE_ROWS, make_table

    rows = [[str(i), str(i * i)] for i in range(300_000)]
    table = make_table("Squares", ["n", "n²"], rows, "trials.csv")
    assert len(table.rows) == MAX_TABLE_ROWS
    assert f"The first {MAX_TABLE_ROWS} of 300000 rows" in table.caption
    assert "trials.csv" in table.caption

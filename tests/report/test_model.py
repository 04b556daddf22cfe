"""The report's model and its escaping: numbers read from the run, text escaped per format."""

from __future__ import annotations

import json
import re
import struct
import zlib
from pathlib import Path

import pytest

from orlcli.report import write_report
from orlcli.report.model import Report, Section, Table, Text, number
from orlcli.report.reader import read_report
from orlcli.report.templating import markdown_text, render_html, render_markdown


def pdf_text(path: Path) -> str:
    from pypdf import PdfReader

    return "\n".join(page.extract_text() for page in PdfReader(path).pages)


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (None, "n/a"),
        (True, "yes"),
        (3, "3"),
        (2.0, "2"),
        (20000.0, "20000"),
        (11327.8, "11328"),
        (0.000181651, "0.0001817"),
        (3.1826e-16, "3.183e-16"),
        (0.3112349, "0.3112"),
        ("12.5", "12.5"),
        ("", "n/a"),
        ("solved", "solved"),
    ],
)
def test_number_reads_like_the_console(value, text) -> None:
    assert number(value) == text


def test_markdown_text_escapes_markup() -> None:
    assert markdown_text("||a||^2 | *x* _y_ [z](w) <b>") == (
        r"\|\|a\|\|^2 \| \*x\* \_y\_ \[z\](w) \<b\>"
    )
    assert markdown_text("two\nlines") == "two lines"


def _report_with(text: str) -> Report:
    table = Table("caption " + text, ("a", "b"), ((text, "1"),), (False, True), "summary.json")
    section = Section("s", "Title " + text, (Text(text), table), command=f"orl x {text}")
    return Report("report " + text, (("Command line", text),), (section,))


def test_user_text_is_escaped_in_html_and_markdown(tmp_path: Path) -> None:
    hostile = "<script>alert(1)</script> | # *bold*"
    html = render_html(_report_with(hostile), tmp_path)
    assert "<script>" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    markdown = render_markdown(_report_with(hostile))
    prose = re.sub(r"(?ms)^```.*?^```", "", markdown)  # code blocks show text verbatim
    assert "<script>" not in prose
    assert f"$ orl x {hostile}" in markdown
    assert r"\<script\>alert(1)\</script\> \| # \*bold\*" in markdown
    # a table row keeps its two cells: the pipe inside the text is escaped
    row = next(line for line in markdown.splitlines() if line.startswith(r"| \<script"))
    assert row.count(" | ") == 1


def test_the_report_follows_the_gauss_run(gauss_run: Path) -> None:
    summary = json.loads((gauss_run / "summary.json").read_text())
    report = read_report(gauss_run)
    (section,) = report.sections
    assert section.command == " ".join(summary["environment"]["argv"])
    tables = [b for _, s in report.walk() for b in s.blocks if isinstance(b, Table)]
    claims = [row for t in tables if t.source.endswith("results.claims") for row in t.rows]
    assert sorted(row[0] for row in claims) == sorted(
        c["statement"] for c in summary["results"]["claims"]
    )
    items = [s.item for _, s in report.walk() if s.item]
    assert items == ["1.1.1(a)", "1.1.1(b)", "1.1.1(c)", "1.1.2(a)", "1.1.2(b)", "1.1.2(c)"]
    assert dict(report.facts)["Seed"] == "5"
    assert dict(report.facts)["Date (UTC)"] == summary["timing"]["started"]
    figures = {b.path for _, s in report.walk() for b in s.blocks if b.kind == "figure"}
    assert figures == {name for name in summary["files"] if name.endswith(".png")}


@pytest.mark.slow
def test_a_changed_result_changes_every_format(gauss_run: Path, copy_of) -> None:
    run = copy_of(gauss_run)
    summary = json.loads((run / "summary.json").read_text())
    summary["results"]["claims"][0]["observed"] = 0.123456789
    summary["results"]["claims"][1]["passed"] = False
    (run / "summary.json").write_text(json.dumps(summary))
    html, md, pdf = write_report(run)
    for text in (html.read_text(), md.read_text(), pdf_text(pdf)):
        assert "0.123457" in text
        assert "FAIL" in text
        assert f"{len(summary['results']['claims']) - 1} of" in text


def _png(path: Path, width: int = 4, height: int = 3) -> None:
    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    rows = b"".join(b"\x00" + b"\x80\x20\x20" * width for _ in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(rows))
        + chunk(b"IEND", b"")
    )


def _gif(path: Path) -> None:
    from PIL import Image

    frames = [Image.new("RGB", (6, 4), color) for color in ("red", "blue")]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=40)


def test_any_command_and_extra_media_get_a_section(tmp_path: Path) -> None:
    """A command without a builder: its scalar results; its unclaimed figures and animations."""
    run = tmp_path / "other"
    run.mkdir()
    summary = {
        "command": "frobnicate",
        "version": "9",
        "config": {"seed": 1, "steps": 10},
        "seed": 1,
        "results": {"score": 0.5, "nested": {"ignored": 1}},
        "files": ["scores.csv", "summary.json"],
        "environment": {},
        "timing": {"wall_seconds": 1.0},
    }
    (run / "summary.json").write_text(json.dumps(summary))
    (run / "scores.csv").write_text("a,b\n1,2\n3,4\n")
    _png(run / "extra.png")
    (run / "media").mkdir()
    _gif(run / "media" / "policy.gif")
    _png(run / "media" / "policy.png", 5, 3)  # the animation's still (not extra.png's twin)
    _gif(run / "media" / "alone.gif")  # no still: the PDF shows its first frame
    report = read_report(run)
    titles = [s.title for _, s in report.walk()]
    assert "Results" in titles
    assert "Other figures and media" in titles
    other = next(s for _, s in report.walk() if s.title == "Other figures and media")
    assert [b.kind for b in other.blocks] == ["figure", "media", "media"]
    assert other.blocks[1].still is None
    assert other.blocks[2].still.path == "media/policy.png"
    html, md, pdf = write_report(run)
    assert 'src="data:image/gif;base64,' in html.read_text()
    assert "(media/policy.gif)" in md.read_text()
    assert "media/policy.gif" in pdf_text(pdf)
    assert "media/alone.gif" in pdf_text(pdf)
    from pypdf import PdfReader

    assert sum(len(page.images) for page in PdfReader(pdf).pages) == 3


def test_a_failed_part_is_reported(tmp_path: Path) -> None:
    run = tmp_path / "multi"
    run.mkdir()
    parts = {
        "part-a": {"command": "gauss", "arguments": ["gauss"], "exit_code": 1, "error": "boom"}
    }
    summary = {"command": "assignment", "seed": 1, "results": {"parts": parts}, "config": {}}
    (run / "summary.json").write_text(json.dumps(summary))
    report = read_report(run)
    part = report.sections[1]
    assert part.command == "orl gauss"
    assert "This part failed (exit code 1): boom" in part.blocks[0].text


def test_the_network_is_read_from_the_installed_source(monkeypatch, tmp_path: Path) -> None:
    import importlib.util

    from orlcli.report.sections.neuroevo import network_source

    excerpt = network_source()[-1]
    spec = importlib.util.find_spec("orlcli.policies.mlp")
    installed = Path(spec.origin).read_text().splitlines()
    assert excerpt.text.splitlines()[0] == "class MLPPolicy(nn.Module):"
    assert "def forward" in excerpt.text
    assert "def set_vector" not in excerpt.text
    first, last = excerpt.caption.split("lines ")[1].split(",")[0].split("-")
    assert excerpt.text == "\n".join(installed[int(first) - 1 : int(last)])

    edited = tmp_path / "mlp.py"
    edited.write_text("class MLPPolicy:\n    def forward(self, x):\n        return 42 * x\n")
    real = importlib.util.find_spec

    def find(name, *args):
        found = real(name, *args)
        if name == "orlcli.policies.mlp":
            found = importlib.util.spec_from_file_location(name, edited)
        return found

    monkeypatch.setattr(importlib.util, "find_spec", find)
    assert "return 42 * x" in network_source()[-1].text


def test_a_directory_without_a_summary_is_refused(tmp_path: Path) -> None:
    from orlcli.errors import ConfigError

    with pytest.raises(ConfigError, match=r"summary\.json"):
        read_report(tmp_path)

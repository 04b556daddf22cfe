"""Reports of neuroevo and doublepole runs show the best policy, animated (PDF: a filmstrip)."""

from __future__ import annotations

from pathlib import Path

import pytest

from orlcli.cli.app import app
from orlcli.report import FILMSTRIP_NAME, MEDIA_NAME, write_report


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ["neuroevo", "--no-bias", "--trials", "1", "--budget", "200", "--test-episodes", "3"],
        ["doublepole", "--optimizer", "random", "--theta-max", "10", "--trials", "3"],
    ],
    ids=["neuroevo", "doublepole"],
)
def test_the_report_embeds_the_best_policy(runner, tmp_path: Path, argv: list[str]) -> None:
    import pypdf

    out = tmp_path / "run"
    args = [*argv, "--budget", "300"] if argv[0] == "doublepole" else argv
    result = runner.invoke(app, [*args, "--seed", "5", "--workers", "1", "-q", "--out", str(out)])
    assert result.exit_code == 0, result.output
    write_report(out)
    assert (out / MEDIA_NAME).read_bytes().startswith(b"GIF8")
    assert (out / FILMSTRIP_NAME).read_bytes().startswith(b"\x89PNG")
    html = (out / "report.html").read_text()
    assert "data:image/gif;base64," in html
    assert "The best policy of the run" in html
    assert f"({MEDIA_NAME})" in (out / "report.md").read_text()
    pdf = pypdf.PdfReader(out / "report.pdf")
    assert "best policy of the run" in "".join(p.extract_text() for p in pdf.pages).lower()
    gif = (out / MEDIA_NAME).read_bytes()
    write_report(out)  # an existing animation is kept: the same run gives the same report
    assert (out / MEDIA_NAME).read_bytes() == gif

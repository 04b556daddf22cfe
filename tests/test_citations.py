"""User-facing text cites documents the user has: never the team's notes or issue numbers."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Built from pieces so that this file does not match itself.
FORBIDDEN = re.compile(
    r"\b" + "SP" + r"EC(\.md)?\b" + r"|\b[Ii]" + r"ssue\s+#?\d+" + r"|shared/" + r"seeds"
)
SUFFIXES = {".py", ".md", ".txt", ".toml", ".cfg", ".html", ".j2", ".jinja"}


def _files() -> list[Path]:
    roots = [ROOT / name for name in ("orlcli", "docs", "bench", "tests", "examples")]
    files = [ROOT / "README.md"]
    for root in roots:
        files += [p for p in root.rglob("*") if p.is_file() and p.suffix in SUFFIXES]
    return sorted(f for f in files if "__pycache__" not in f.parts)


@pytest.mark.parametrize("path", _files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_citation_of_documents_the_user_does_not_have(path: Path) -> None:
    text = path.read_text(encoding="utf-8", errors="replace")
    hits = [
        f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)}"
        for m in FORBIDDEN.finditer(text)
    ]
    assert not hits, "cite the assignment, the paper, Shark or a docs page instead:\n" + "\n".join(
        hits
    )


def test_the_rule_catches_what_it_should() -> None:
    assert FORBIDDEN.search("see " + "SP" + "EC.md")
    assert FORBIDDEN.search("fixed in " + "is" + "sue 12")
    assert not FORBIDDEN.search("a known issue with pycma")

"""docs/architecture.md is a true map: every package and module it names exists, and every
package and top-level module of orlcli is on it."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "architecture.md"


def _map_lines() -> list[str]:
    text = PAGE.read_text(encoding="utf-8")
    block = text.split("```\norlcli/", 1)[1].split("```", 1)[0]
    return ["orlcli/" + block.splitlines()[0], *block.splitlines()[1:]]


def _named() -> set[str]:
    return {m.group(1) for line in _map_lines() if (m := re.match(r"^(orlcli/\S+)", line))}


def test_every_name_on_the_map_exists() -> None:
    for name in _named():
        assert (ROOT / name).exists(), name


def test_every_package_and_module_of_orlcli_is_on_the_map() -> None:
    named = _named()
    packages = {
        f"orlcli/{p.name}/" for p in (ROOT / "orlcli").iterdir() if (p / "__init__.py").is_file()
    }
    modules = {
        f"orlcli/{p.name}" for p in (ROOT / "orlcli").glob("*.py") if p.name != "__init__.py"
    }
    assert packages | modules <= named, sorted((packages | modules) - named)

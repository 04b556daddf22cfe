"""The CLI reference is current, every command and option has help, every command has a page."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import typer

from orlcli.cli.app import app
from orlcli.cli.reference import reference_markdown

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = sorted(typer.main.get_command(app).commands)
REGENERATE = "run: python -m orlcli.cli.reference > docs/cli.md"


def _sections(text: str) -> dict[str, str]:
    """The reference cut at its command headings: ``"preamble"``, then one part per command."""
    parts = re.split(r"(?m)^(?=## `orl )", text)
    return {"preamble": parts[0], **{part.split("`")[1][4:]: part for part in parts[1:]}}


@pytest.mark.parametrize("section", ["preamble", *COMMANDS])
def test_cli_reference_is_current(section: str) -> None:
    """One test per command, so a stale entry names its command."""
    expected = _sections(reference_markdown(app))
    actual = _sections((ROOT / "docs" / "cli.md").read_text())
    assert list(actual) == list(expected), REGENERATE  # the same commands, in the same order
    assert actual[section] == expected[section], REGENERATE


def test_every_command_and_option_has_help_and_a_page() -> None:
    group = typer.main.get_command(app)
    readme = (ROOT / "README.md").read_text()
    index = (ROOT / "docs" / "index.md").read_text()
    for name, command in group.commands.items():
        assert (command.help or "").strip(), name
        for param in command.params:
            assert (getattr(param, "help", "") or "").strip(), f"{name} {param.name}"
        assert (ROOT / "docs" / f"{name}.md").is_file(), name
        assert f"orl {name}" in readme, name
        assert f"{name}.md" in index, name


def test_every_module_has_a_docstring() -> None:
    import ast

    for path in (ROOT / "orlcli").rglob("*.py"):
        tree = ast.parse(path.read_text())
        assert ast.get_docstring(tree), path

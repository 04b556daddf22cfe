"""The CLI reference (docs/cli.md), generated from the commands' own help and options.

``python -m orlcli.cli.reference > docs/cli.md`` regenerates it; a test checks
that the file is current and that every command and option has help.
"""

from __future__ import annotations

from typing import Any

import typer


def _default_text(param: Any) -> str:
    default = param.default
    if callable(default) or default is None or getattr(param, "show_default", True) is False:
        return ""
    if isinstance(default, (list, tuple)):
        default = ",".join(map(str, default)) if default else ""
        if not default:
            return ""
    if getattr(param, "is_flag", False) and getattr(param, "secondary_opts", None):
        name = param.opts[0] if default else param.secondary_opts[0]
        return f"`{name}`"
    if getattr(param, "is_flag", False):
        return "off" if not default else "on"
    return f"`{default}`"


def _names(param: Any) -> str:
    names = list(param.opts) + list(getattr(param, "secondary_opts", []) or [])
    if getattr(param, "is_flag", False) and param.secondary_opts:
        names = [f"{param.opts[0]}/{param.secondary_opts[0]}"]
    return ", ".join(f"`{n}`" for n in names)


def reference_markdown(app: typer.Typer) -> str:
    group = typer.main.get_command(app)
    lines = [
        "# CLI reference",
        "",
        "Generated from the commands' help by `python -m orlcli.cli.reference > docs/cli.md`;",
        "a test keeps it in step with `orl COMMAND --help`.",
        "",
        "Exit codes: 0 success; 1 a failed check or run-time failure; 2 bad input;",
        "130 interrupted.",
        "",
    ]
    for name in sorted(group.commands):
        command = group.commands[name]
        lines += [f"## `orl {name}`", "", (command.help or "").strip(), ""]
        lines += ["| option | default | meaning |", "|---|---|---|"]
        for param in command.params:
            if param.name == "help":
                continue
            help_text = " ".join((getattr(param, "help", "") or "").split()).replace("|", "\\|")
            lines.append(f"| {_names(param)} | {_default_text(param)} | {help_text} |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    from orlcli.cli.app import app

    print(reference_markdown(app), end="")


if __name__ == "__main__":
    main()

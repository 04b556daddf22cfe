"""The CLI reference (docs/cli.md), generated from the commands' own help and options.

``python -m orlcli.cli.reference > docs/cli.md`` regenerates it; a test checks
that the file is current and that every command and option has help.
"""

from __future__ import annotations

from typing import Any

import typer
from typer.core import TyperGroup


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


#: Width of the help text in a terminal of 80 or more columns (click's cap of 80, less 2).
HELP_WIDTH = 78


def rendered_help(group: TyperGroup, name: str) -> str:
    """Exactly what ``orl NAME --help`` prints on a terminal ``HELP_WIDTH`` columns wide."""
    # typer.Context: the click Typer vendors, which its commands are made of
    root = typer.Context(
        group,
        info_name="orl",
        **group.context_settings,
        terminal_width=HELP_WIDTH,
        max_content_width=HELP_WIDTH,
    )
    command = group.commands[name]
    ctx = typer.Context(
        command,
        info_name=name,
        parent=root,
        terminal_width=HELP_WIDTH,
        max_content_width=HELP_WIDTH,
    )
    return command.get_help(ctx)


def reference_markdown(app: typer.Typer) -> str:
    group = typer.main.get_command(app)
    assert isinstance(group, TyperGroup), "the orl app is a group of commands"
    lines = [
        "# CLI reference",
        "",
        "Generated from the commands' help by `python -m orlcli.cli.reference > docs/cli.md`;",
        "a test keeps it in step with `orl COMMAND --help`.",
        "",
        "## Exit codes",
        "",
        "| code | meaning |",
        "|---|---|",
        "| 0 | success |",
        "| 1 | a check failed (`gauss`, `shape` verdicts) or a run failed |",
        "| 2 | bad usage or input: one line names the option and what it accepts |",
        "| 70 | an internal error (a bug); `ORL_DEBUG=1` shows the traceback |",
        "| 130 | interrupted by Ctrl-C (SIGINT); finished work is kept |",
        "| 143 | terminated (SIGTERM); finished work is kept |",
        "",
        "Shell completion: `orl --install-completion` (bash, zsh, fish), or",
        "`orl --show-completion` to print the script.",
        "",
        "## Config files",
        "",
        "Every command takes `--config FILE.toml`, whose top-level keys set the defaults of",
        "that command's options: a key is the option's long name without its dashes, with `-`",
        "or `_` (`test-episodes = 100`), a flag takes `true` or `false`, and an option that",
        "takes a comma-separated list takes a TOML array (`sigma0 = [0.1, 1]`). The command",
        "line overrides the file; an unknown key or a value of the wrong type is exit 2, and",
        "`summary.json` records the file under `config_file` (path, SHA-256, the options it",
        "set). See [config.md](config.md) and `examples/neuroevo.toml`.",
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
        lines += ["", "```text", rendered_help(group, name).rstrip(), "```", ""]
    return "\n".join(lines)


def main() -> None:
    from orlcli.cli.app import app

    print(reference_markdown(app), end="")


if __name__ == "__main__":
    main()

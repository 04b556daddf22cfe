"""Read a run directory into a ``Report``: the title page, then what the run holds.

A run directory is one command's (its ``summary.json`` names the command) or a
multi-part run's such as ``orl assignment``'s, whose ``results.parts`` lists the
parts in order, each in its own sub-directory with its own ``summary.json``. Each
command has a section builder in ``orlcli.report.sections``; a command without one
gets the generic section (its scalar results, its tables and figures). Figures and
media that no builder claims are collected under "Other figures and media", so new
outputs (an animation, say) appear in the report before a builder knows them.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from orlcli.errors import ConfigError
from orlcli.report import sections as parts
from orlcli.report.model import Report, Section, Table, Text, number
from orlcli.report.runfiles import SUMMARY, RunFiles, anchor, command_line, part_command

# ----------------------------------------------------------------------------- the report


def read_report(run_dir: Path) -> Report:
    """The report of the run in ``run_dir``: every number read from its files."""
    run_dir = Path(run_dir)
    run = RunFiles(run_dir)
    summary = run.summary
    command = summary["command"]
    quick = _quick_notice(summary)
    argv = command_line((summary.get("environment") or {}).get("argv"))
    if _is_multi_part(run.results):
        sections = [_overview(run, argv)]
        for name, entry in run.results["parts"].items():
            sections.append(_part_section(run, name, entry))
        extra = run.unclaimed_media(skip=tuple(f"{name}/" for name in run.results["parts"]))
        title = f"orl {command}: {parts.title_of(command)}"
    else:
        subsections = _shown([*_built(run), parts.settings(run)])
        extra = run.unclaimed_media()
        sections = [
            Section(
                anchor(command),
                f"orl {command}: {parts.title_of(command)}",
                subsections=tuple(_qualified(s, anchor(command)) for s in subsections),
                command=argv,
                notice=quick,
            )
        ]
        title = f"orl {command}: report"
    if extra:
        sections.append(Section("other-media", "Other figures and media", tuple(extra)))
    if run.skipped:
        sections.append(_skipped(run))
    timing = summary.get("timing") or {}
    return Report(
        title=title,
        facts=tuple(_facts(summary, argv)),
        sections=tuple(sections),
        notice=quick,
        date=timing.get("started") if isinstance(timing.get("started"), str) else None,
    )


#: What a part's name may be: one plain directory name inside the run.
_PART_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


def _is_multi_part(results: Any) -> bool:
    parts = results.get("parts") if isinstance(results, dict) else None
    return (
        isinstance(parts, dict)
        and bool(parts)
        and all(
            isinstance(name, str)
            and _PART_NAME.match(name) is not None
            and isinstance(entry, dict)
            and isinstance(entry.get("command"), str)
            for name, entry in parts.items()
        )
    )


def part_names(results: Any) -> list[str]:
    """The parts of a multi-part run's results, in order; none for a single command's."""
    return list(results["parts"]) if _is_multi_part(results) else []


def _built(run: RunFiles) -> list[Section]:
    """The sections of ``run``'s builder; a summary.json of the wrong shape is bad input."""
    builder = parts.BUILDERS.get(run.summary["command"], parts.generic)
    try:
        return builder(run)
    except (KeyError, TypeError, AttributeError, IndexError, ValueError) as error:
        if isinstance(error, ConfigError):
            raise
        path = run.path / SUMMARY
        raise ConfigError(
            "dir",
            f"a {SUMMARY} with the fields and types orl writes for {run.summary['command']}",
            f"{path}: {type(error).__name__}: {error}",
        ) from None


def _skipped(run: RunFiles) -> Section:
    rows = tuple((name, reason) for name, reason in sorted(run.skipped.items()))
    table = Table(
        "Files of the run directory that the report did not read or show, and why",
        ("file", "reason"),
        rows,
        (False, False),
        ".",
    )
    return Section("skipped-files", "Files skipped", (table,))


def _quick_notice(summary: dict[str, Any]) -> str | None:
    if isinstance(summary.get("quick"), str):
        return summary["quick"]
    results = summary.get("results") or {}
    if isinstance(results, dict) and isinstance(results.get("quick"), str):
        return results["quick"]  # a command's own banner (``orl paper --quick``)
    if isinstance(results, dict) and results.get("quick") is True:
        from orlcli.output.writers import QUICK_BANNER

        return QUICK_BANNER
    return None


def _facts(summary: dict[str, Any], argv: str | None) -> list[tuple[str, str]]:
    environment = summary.get("environment") or {}
    timing = summary.get("timing") or {}
    libraries = ", ".join(
        f"{name} {version}"
        for name, version in environment.items()
        if name not in ("python", "platform", "argv") and isinstance(version, str)
    )
    machine = environment.get("platform") or "not recorded"
    facts = [
        ("Command line", argv or f"orl {summary['command']} (command line not recorded)"),
        ("Seed", number(summary.get("seed"))),
        ("orl version", str(summary.get("version", "not recorded"))),
        ("Date (UTC)", timing.get("started") or "not recorded"),
        ("Wall time", f"{number(timing.get('wall_seconds'))} s"),
        ("Machine", machine),
        ("Python", str(environment.get("python", "not recorded"))),
    ]
    if libraries:
        facts.append(("Libraries", libraries))
    return facts


def _overview(run: RunFiles, argv: str | None) -> Section:
    rows = []
    for name, entry in run.results["parts"].items():
        code = entry.get("exit_code")
        rows.append(
            (
                parts.part_title(name),
                part_command(entry) or entry["command"],
                number(code),
                "ok" if code == 0 else "FAILED",
            )
        )
    table = Table(
        "Every part of the run, its command line and its exit code",
        ("part", "command", "exit code", "verdict"),
        tuple(rows),
        (False, False, True, False),
        SUMMARY,
    )
    blocks: list[Any] = [table]
    blocks.append(
        Text(
            "Each section below opens with the command that produced it; run alone, that "
            "command writes the same files. Every number is read from the run's summary.json "
            "and CSV files."
        )
    )
    return Section("overview", "Overview", tuple(blocks), command=argv)


def _part_section(run: RunFiles, name: str, entry: dict[str, Any]) -> Section:
    title = parts.part_title(name)
    command = part_command(entry)
    part = run.part(name)
    if entry.get("error") is not None or not part.has(SUMMARY):
        failure = entry.get("error") or f"no {SUMMARY} in {name}/"
        blocks = (
            Text(f"This part failed (exit code {number(entry.get('exit_code'))}): {failure}"),
        )
        return Section(anchor(name), title, blocks, command=command)
    subsections = _shown([*_built(part), parts.settings(part)])
    extra = part.unclaimed_media()
    if extra:
        subsections.append(Section("other-media", "Other figures and media", tuple(extra)))
    return Section(
        anchor(name),
        title,
        subsections=tuple(_qualified(s, anchor(name)) for s in subsections),
        command=command,
        notice=_quick_notice(part.summary),
    )


def _shown(sections: list[Section]) -> list[Section]:
    """The sections that have something to show."""
    return [s for s in sections if s.blocks or s.subsections]


def _qualified(section: Section, parent: str) -> Section:
    """``section`` with its anchor, and its subsections', made unique under ``parent``."""
    from dataclasses import replace

    own = f"{parent}-{section.anchor}"
    return replace(
        section, anchor=own, subsections=tuple(_qualified(s, own) for s in section.subsections)
    )

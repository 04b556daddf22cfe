"""Read a run directory into a ``Report``: the title page, then what the run holds.

A run directory is one command's (its ``summary.json`` names the command) or a
multi-part run's such as ``orl assignment``'s, whose ``results.parts`` lists the
parts in order, each in its own sub-directory with its own ``summary.json``. Each
command has a section builder in ``orlcli.report.parts``; a command without one
gets the generic section (its scalar results, its tables and figures). Figures and
media that no builder claims are collected under "Other figures and media", so new
outputs (an animation, say) appear in the report before a builder knows them.
"""

from __future__ import annotations

import csv
import json
import re
import struct
from functools import cached_property
from pathlib import Path
from typing import Any

from orlcli.errors import ConfigError
from orlcli.report.model import Figure, Media, Report, Section, Table, Text, number

SUMMARY = "summary.json"
#: Media a report shows, by file suffix (PNGs are figures; the rest are ``Media``).
MEDIA_TYPES = {".gif": "image/gif", ".mp4": "video/mp4", ".webm": "video/webm"}


class RunFiles:
    """One run directory, or one part's sub-directory of it, as the report reads it.

    ``prefix`` is the sub-directory's path inside the run (``""`` for the run itself);
    every path a block holds is relative to the run, so it carries the prefix.
    ``claimed`` collects the figure and media files the sections show.
    """

    def __init__(self, root: Path, prefix: str = "", claimed: set[str] | None = None) -> None:
        self.root = root
        self.prefix = prefix
        self.claimed = set() if claimed is None else claimed

    @property
    def path(self) -> Path:
        return self.root / self.prefix if self.prefix else self.root

    def rel(self, name: str) -> str:
        return f"{self.prefix}{name}"

    @cached_property
    def summary(self) -> dict[str, Any]:
        return read_summary(self.path)

    @property
    def results(self) -> dict[str, Any]:
        return self.summary.get("results") or {}

    @property
    def config(self) -> dict[str, Any]:
        return self.summary.get("config") or {}

    def has(self, name: str) -> bool:
        return (self.path / name).is_file()

    def csv(self, name: str) -> list[dict[str, str]]:
        """The rows of a CSV file of the run (an empty list when the run did not write it)."""
        if not self.has(name):
            return []
        with open(self.path / name, newline="", encoding="utf-8") as handle:
            return list(csv.DictReader(handle))

    def figure(self, name: str, caption: str) -> Figure | None:
        """The PNG ``name`` as a figure, or None when the run wrote no such file."""
        if not self.has(name):
            return None
        self.claimed.add(self.rel(name))
        width, height = png_size(self.path / name)
        return Figure(self.rel(name), caption, width, height)

    def media(self, name: str, caption: str, still: str | None = None) -> Media | None:
        """The animation ``name`` (GIF, MP4, WebM), with the PNG ``still`` for paper, or None.

        Where a builder places an animation (of a learned policy, say); files it does not
        claim are shown under "Other figures and media" anyway.
        """
        mime = MEDIA_TYPES.get(Path(name).suffix.lower())
        if mime is None or not self.has(name):
            return None
        self.claimed.add(self.rel(name))
        frame = self.figure(still, f"a frame of {name}") if still else None
        return Media(self.rel(name), caption, mime, frame)

    def figures(self, *named: tuple[str, str]) -> list[Figure | Text]:
        """The named PNGs that exist, or a sentence saying the run wrote none of them."""
        found: list[Figure | Text] = [
            f for f in (self.figure(name, caption) for name, caption in named) if f
        ]
        if not found:
            files = ", ".join(name for name, _ in named)
            found.append(Text(f"The run wrote none of its figures ({files}), as with --no-plots."))
        return found

    def unclaimed_media(self, skip: tuple[str, ...] = ()) -> list[Figure | Media]:
        """Figures and media under this directory that no section showed, by path."""
        found: list[Figure | Media] = []
        for path in sorted(self.path.rglob("*")):
            relative = path.relative_to(self.root).as_posix()
            inside = path.relative_to(self.path).as_posix()
            if not path.is_file() or relative in self.claimed or inside.startswith(skip):
                continue
            if path.suffix.lower() == ".png" and not _is_still(path):
                found.append(self.figure(inside, inside))  # type: ignore[arg-type]
            elif path.suffix.lower() in MEDIA_TYPES:
                still = path.with_suffix(".png").relative_to(self.path).as_posix()
                found.append(self.media(inside, inside, still))  # type: ignore[arg-type]
        return found


def _is_still(path: Path) -> bool:
    """A PNG next to an animation of the same name is that animation's still."""
    return any(path.with_suffix(suffix).is_file() for suffix in MEDIA_TYPES)


def png_size(path: Path) -> tuple[int, int]:
    """Width and height of a PNG, from its IHDR chunk (no image library needed)."""
    with open(path, "rb") as handle:
        head = handle.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        raise ConfigError("dir", "a run directory whose .png files are PNG images", str(path))
    return struct.unpack(">II", head[16:24])


def read_summary(directory: Path) -> dict[str, Any]:
    path = directory / SUMMARY
    if not path.is_file():
        raise ConfigError("dir", f"a run directory holding {SUMMARY}", str(directory))
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as error:
        raise ConfigError("dir", f"a run directory whose {SUMMARY} is JSON", str(path)) from error
    if not isinstance(summary, dict) or not isinstance(summary.get("command"), str):
        raise ConfigError("dir", f"a {SUMMARY} written by orl (with a command)", str(path))
    return summary


def anchor(text: str) -> str:
    """A lower-case id from ``text`` (letters, digits and hyphens)."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def command_line(words: Any) -> str | None:
    """A recorded argument list as one shell line, quoted where needed (None if not a list)."""
    import shlex

    if not isinstance(words, list) or not all(isinstance(w, str) for w in words):
        return None
    return shlex.join(words)


def part_command(entry: dict[str, Any]) -> str | None:
    """The ``orl`` command line of one part of a multi-part run."""
    arguments = entry.get("arguments")
    return command_line(["orl", *arguments]) if isinstance(arguments, list) else None


# ----------------------------------------------------------------------------- the report


def read_report(run_dir: Path) -> Report:
    """The report of the run in ``run_dir``: every number read from its files."""
    from orlcli.report import parts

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
        builder = parts.BUILDERS.get(command, parts.generic)
        subsections = _shown([*builder(run), parts.settings(run)])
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
    timing = summary.get("timing") or {}
    return Report(
        title=title,
        facts=tuple(_facts(summary, argv)),
        sections=tuple(sections),
        notice=quick,
        date=timing.get("started") if isinstance(timing.get("started"), str) else None,
    )


def _is_multi_part(results: Any) -> bool:
    parts = results.get("parts") if isinstance(results, dict) else None
    return isinstance(parts, dict) and all(
        isinstance(entry, dict) and isinstance(entry.get("command"), str)
        for entry in parts.values()
    )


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
    from orlcli.report import parts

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
    from orlcli.report import parts

    title = parts.part_title(name)
    command = part_command(entry)
    part = RunFiles(run.root, f"{name}/", run.claimed)
    if entry.get("error") is not None or not (part.path / SUMMARY).is_file():
        failure = entry.get("error") or f"no {SUMMARY} in {name}/"
        blocks = (
            Text(f"This part failed (exit code {number(entry.get('exit_code'))}): {failure}"),
        )
        return Section(anchor(name), title, blocks, command=command)
    builder = parts.BUILDERS.get(part.summary["command"], parts.generic)
    subsections = _shown([*builder(part), parts.settings(part)])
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

"""A run directory as the report reads it: its summary.json, CSVs, figures and media.

The leaf of the report package: it imports nothing of ``orlcli.report`` but the
model, so the section builders (``orlcli.report.sections``) and the report reader
(``orlcli.report.reader``) both use it without importing each other.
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
from orlcli.report.model import Figure, Media, Text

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
        width, height, dpi = png_info(self.path / name)
        return Figure(self.rel(name), caption, width, height, dpi)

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
    width, height, _ = png_info(path)
    return width, height


#: The resolution assumed for a PNG that does not state one (no pHYs chunk).
DEFAULT_DPI = 100.0


def png_info(path: Path) -> tuple[int, int, float]:
    """Width, height and resolution (dots per inch) of a PNG, from IHDR and pHYs.

    matplotlib writes its ``dpi`` into pHYs; a PNG without one reads as ``DEFAULT_DPI``.
    Only the chunks before the image data are read.
    """
    with open(path, "rb") as handle:
        head = handle.read(24)
        if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
            raise ConfigError("dir", "a run directory whose .png files are PNG images", str(path))
        width, height = struct.unpack(">II", head[16:24])
        handle.seek(8)
        dpi = DEFAULT_DPI
        for _ in range(64):  # the pHYs chunk comes before IDAT, among the first few
            header = handle.read(8)
            if len(header) < 8:
                break
            length, name = struct.unpack(">I4s", header)
            if name == b"IDAT":
                break
            if name == b"pHYs" and length == 9:
                x_per_metre, _, unit = struct.unpack(">IIB", handle.read(9))
                if unit == 1 and x_per_metre > 0:
                    dpi = x_per_metre * 0.0254
                break
            handle.seek(length + 4, 1)
    return width, height, dpi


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

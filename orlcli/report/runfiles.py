"""A run directory as the report reads it: its summary.json, CSVs, figures and media.

The leaf of the report package: it imports nothing of ``orlcli.report`` but the
model, so the section builders (``orlcli.report.sections``) and the report reader
(``orlcli.report.reader``) both use it without importing each other.

A report reads only what belongs to the run: a file is read or embedded only if it
is a regular file whose resolved path lies inside the run directory, and only up to
a size fixed before the read starts. Anything else (a symlink out of the run, a FIFO,
a device, a file too large, an image that does not decode) is skipped and named in
``skipped``, which the report lists; it is never followed.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import stat
import struct
from functools import cached_property
from pathlib import Path
from typing import Any

from orlcli.errors import ConfigError
from orlcli.report.model import Figure, Media, Text

SUMMARY = "summary.json"
#: Media a report shows, by file suffix (PNGs are figures; the rest are ``Media``).
MEDIA_TYPES = {".gif": "image/gif", ".mp4": "video/mp4", ".webm": "video/webm"}
#: The largest files a report reads, in bytes: summary.json, a CSV, a figure or animation.
MAX_SUMMARY_BYTES = 16 * 2**20
MAX_CSV_BYTES = 64 * 2**20
MAX_MEDIA_BYTES = 64 * 2**20
MAX_TEXT_BYTES = 4096  # a caption file such as best_policy.txt
#: How many directory entries the search for unclaimed figures looks at, at most.
MAX_ENTRIES = 20_000
#: How deeply summary.json may nest (orl writes a few levels; JSON bombs go deeper).
MAX_DEPTH = 64


def regular_inside(path: Path, root: Path) -> Path | None:
    """``path`` resolved, if it is a regular file inside ``root`` (after resolving both)."""
    try:
        resolved = path.resolve(strict=True)
        inside = resolved.is_relative_to(root.resolve(strict=True))
        return resolved if inside and stat.S_ISREG(os.stat(resolved).st_mode) else None
    except (OSError, RuntimeError):  # missing, a loop of links, no permission
        return None


def read_bounded(path: Path, limit: int) -> bytes | None:
    """The bytes of ``path``, or None if it holds more than ``limit`` (checked as it reads)."""
    with open(path, "rb") as handle:
        data = handle.read(limit + 1)
    return None if len(data) > limit else data


class RunFiles:
    """One run directory, or one part's sub-directory of it, as the report reads it.

    ``prefix`` is the sub-directory's path inside the run (``""`` for the run itself);
    every path a block holds is relative to the run, so it carries the prefix.
    ``claimed`` collects the figure and media files the sections show.
    """

    def __init__(
        self,
        root: Path,
        prefix: str = "",
        claimed: set[str] | None = None,
        skipped: dict[str, str] | None = None,
    ) -> None:
        self.root = root
        self.prefix = prefix
        self.claimed = set() if claimed is None else claimed
        #: Files of the run the report did not read or show, with the reason.
        self.skipped: dict[str, str] = {} if skipped is None else skipped

    def part(self, name: str) -> RunFiles:
        """The files of part ``name`` (a sub-directory), sharing what is claimed and skipped."""
        return RunFiles(self.root, f"{self.prefix}{name}/", self.claimed, self.skipped)

    def skip(self, name: str, reason: str) -> None:
        self.skipped.setdefault(self.rel(name), reason)

    def file(self, name: str) -> Path | None:
        """The file ``name`` if it belongs to the run (regular, inside it); None otherwise.

        A name that exists but does not belong (a symlink out of the run, a FIFO, a
        directory) is noted as skipped.
        """
        path = self.path / name
        found = regular_inside(path, self.root)
        if found is None and (path.is_symlink() or path.exists()):
            self.skip(name, "not a regular file inside the run directory")
        return found

    @property
    def path(self) -> Path:
        return self.root / self.prefix if self.prefix else self.root

    def rel(self, name: str) -> str:
        return f"{self.prefix}{name}"

    @cached_property
    def summary(self) -> dict[str, Any]:
        return read_summary(self.path, self.root)

    @property
    def results(self) -> dict[str, Any]:
        return self.summary.get("results") or {}

    @property
    def config(self) -> dict[str, Any]:
        return self.summary.get("config") or {}

    def has(self, name: str) -> bool:
        return self.file(name) is not None

    def text(self, name: str) -> str | None:
        """A short text file of the run (a caption), or None if it is missing or too long."""
        path = self.file(name)
        data = None if path is None else read_bounded(path, MAX_TEXT_BYTES)
        if path is not None and data is None:
            self.skip(name, f"larger than {MAX_TEXT_BYTES} bytes")
        try:
            return None if data is None else data.decode("utf-8").strip()
        except UnicodeDecodeError:
            self.skip(name, "not UTF-8 text")
            return None

    def csv(self, name: str, columns: tuple[str, ...] = ()) -> list[dict[str, str]]:
        """The rows of a CSV file of the run (an empty list when the run did not write it).

        A CSV larger than ``MAX_CSV_BYTES`` is skipped; one that is not UTF-8 CSV, or
        lacks one of the ``columns`` its writer writes, is an error naming the file.
        """
        path = self.file(name)
        if path is None:
            return []
        data = read_bounded(path, MAX_CSV_BYTES)
        if data is None:
            self.skip(name, f"larger than {MAX_CSV_BYTES // 2**20} MiB")
            return []
        try:
            reader = csv.DictReader(io.StringIO(data.decode("utf-8"), newline=""))
            rows = list(reader)
        except (UnicodeDecodeError, csv.Error) as error:
            raise ConfigError(
                "dir", "a run directory whose CSV files are UTF-8 CSV", f"{path}: {error}"
            ) from error
        missing = [c for c in columns if c not in (reader.fieldnames or [])]
        if missing:
            raise ConfigError(
                "dir", f"a {name} with the columns orl writes", f"{path}: no column {missing[0]}"
            )
        return rows

    def figure(self, name: str, caption: str) -> Figure | None:
        """The PNG ``name`` as a figure, or None when the run wrote no such file.

        A PNG that does not decode, or is larger than ``MAX_MEDIA_BYTES``, is skipped.
        """
        path = self.file(name)
        if path is None:
            return None
        self.claimed.add(self.rel(name))
        problem = broken_image(path, "PNG")
        if problem:
            self.skip(name, problem)
            return None
        width, height, dpi = png_info(path)
        return Figure(self.rel(name), caption, width, height, dpi)

    def media(self, name: str, caption: str, still: str | None = None) -> Media | None:
        """The animation ``name`` (GIF, MP4, WebM), with the PNG ``still`` for paper, or None.

        Where a builder places an animation (of a learned policy, say); files it does not
        claim are shown under "Other figures and media" anyway.
        """
        mime = MEDIA_TYPES.get(Path(name).suffix.lower())
        path = self.file(name) if mime else None
        if mime is None or path is None:
            return None
        self.claimed.add(self.rel(name))
        problem = broken_image(path, "GIF") if mime == "image/gif" else broken_video(path, mime)
        if problem:
            self.skip(name, problem)
            return None
        frame = self.figure(still, f"a frame of {name}") if still and self.has(still) else None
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
        """Figures and media under this directory that no section showed, by path.

        The walk does not follow symlinked directories and stops after ``MAX_ENTRIES``.
        """
        found: list[Figure | Media] = []
        for path in _walk(self.path):
            relative = path.relative_to(self.root).as_posix()
            inside = path.relative_to(self.path).as_posix()
            suffix = path.suffix.lower()
            if relative in self.claimed or inside.startswith(skip):
                continue
            if suffix == ".png" and not _is_still(path):
                figure = self.figure(inside, inside)
                if figure is not None:
                    found.append(figure)
            elif suffix in MEDIA_TYPES:
                still = path.with_suffix(".png").relative_to(self.path).as_posix()
                media = self.media(inside, inside, still)
                if media is not None:
                    found.append(media)
        return found


def _walk(directory: Path) -> list[Path]:
    """The files under ``directory`` with a figure's or a medium's suffix, sorted, bounded."""
    suffixes = {".png", *MEDIA_TYPES}
    found: list[Path] = []
    seen = 0
    for top, dirs, files in os.walk(directory, followlinks=False):
        dirs.sort()
        seen += len(dirs) + len(files)
        if seen > MAX_ENTRIES:
            break
        found += [Path(top) / f for f in files if Path(f).suffix.lower() in suffixes]
    return sorted(found)


def broken_image(path: Path, kind: str) -> str | None:
    """Why the image at ``path`` cannot be shown (too large, not a ``kind``), or None."""
    from PIL import Image, UnidentifiedImageError

    if os.stat(path).st_size > MAX_MEDIA_BYTES:
        return f"larger than {MAX_MEDIA_BYTES // 2**20} MiB"
    try:
        with Image.open(path) as image:
            if image.format != kind:
                return f"not a {kind} image"
            image.verify()
        with Image.open(path) as image:
            image.load()  # verify() does not decode the pixels; a truncated file fails here
    except (OSError, UnidentifiedImageError, SyntaxError, ValueError) as error:
        return f"not a readable {kind} image ({error})"
    return None


#: The first bytes of each video type the report plays.
_VIDEO_MAGIC = {"video/mp4": (4, b"ftyp"), "video/webm": (0, b"\x1a\x45\xdf\xa3")}


def broken_video(path: Path, mime: str) -> str | None:
    """Why the video at ``path`` cannot be embedded (too large, not of its type), or None."""
    if os.stat(path).st_size > MAX_MEDIA_BYTES:
        return f"larger than {MAX_MEDIA_BYTES // 2**20} MiB"
    offset, magic = _VIDEO_MAGIC[mime]
    with open(path, "rb") as handle:
        head = handle.read(offset + len(magic))
    return None if head[offset:] == magic else f"not a {mime} file"


def _is_still(path: Path) -> bool:
    """A PNG next to an animation of the same name is that animation's still."""
    return any(path.with_suffix(suffix).exists() for suffix in MEDIA_TYPES)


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


def read_summary(directory: Path, root: Path | None = None) -> dict[str, Any]:
    """The ``summary.json`` of ``directory``, checked before and after it is read.

    It must be a regular file inside ``root`` (default: ``directory``) of at most
    ``MAX_SUMMARY_BYTES``, JSON nested at most ``MAX_DEPTH`` deep, an object with a
    ``command``, and ``results`` and ``config`` objects where present.
    """
    path = directory / SUMMARY
    found = regular_inside(path, directory if root is None else root)
    if found is None:
        raise ConfigError(
            "dir", f"a run directory holding {SUMMARY} (a regular file inside it)", str(directory)
        )
    data = read_bounded(found, MAX_SUMMARY_BYTES)
    if data is None:
        raise ConfigError("dir", f"a {SUMMARY} of at most {MAX_SUMMARY_BYTES // 2**20} MiB", path)
    try:
        text = data.decode("utf-8")
        if _depth(text) > MAX_DEPTH:
            raise ValueError(f"nested more than {MAX_DEPTH} deep")
        summary = json.loads(text)
    except (ValueError, UnicodeDecodeError, RecursionError) as error:
        raise ConfigError(
            "dir", f"a run directory whose {SUMMARY} is JSON", f"{path}: {error}"
        ) from None
    if not isinstance(summary, dict) or not isinstance(summary.get("command"), str):
        raise ConfigError("dir", f"a {SUMMARY} written by orl (with a command)", str(path))
    for field in ("results", "config"):
        if summary.get(field) is not None and not isinstance(summary[field], dict):
            raise ConfigError("dir", f"a {SUMMARY} whose {field} is an object", str(path))
    return summary


_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_NOT_BRACKET = re.compile(r"[^\[\]{}]+")


def _depth(text: str) -> int:
    """How deeply the JSON ``text`` nests (strings skipped), without parsing it."""
    depth = deepest = 0
    for char in _NOT_BRACKET.sub("", _STRING.sub("", text)):
        depth += 1 if char in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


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

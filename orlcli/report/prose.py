"""The package's prose (Markdown with LaTeX math) in each output format, through pandoc.

A ``Prose`` block's source is written once; pandoc's reader parses it, math
included (texmath), and its writers give the three forms:

- ``gfm``: GitHub-flavoured Markdown, math as ``$`...`$`` and ```` ```math ```` blocks,
  which GitHub renders;
- ``html``: HTML5 with MathML, which browsers render offline without a script;
- ``typst``: Typst markup, math as Typst math, typeset in the PDF.

All the prose of a report goes through pandoc in one call per format: the blocks are
joined with a marker paragraph and split again afterwards. Raw HTML, raw TeX and
raw attributes are off in the reader, so no source can inject markup into a format.
pandoc is the binary that the ``pypandoc-binary`` wheel installs.
"""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from functools import cache

#: The formats a source converts to (pandoc's writer names).
WRITERS = {"gfm": "gfm", "html": "html5", "typst": "typst"}
#: pandoc's Markdown, less everything that passes raw markup through.
READER = "markdown-raw_html-raw_tex-raw_attribute-native_divs-native_spans-fenced_divs"
#: A paragraph no source contains, written between the blocks of one call.
MARKER = "ORLPROSEBLOCKBREAK"
#: Seconds pandoc may take for one report's prose before the report fails.
TIMEOUT_S = 60


class ProseError(RuntimeError):
    """pandoc is missing, failed or took too long."""


@cache
def pandoc_path() -> str:
    try:
        import pypandoc
    except ImportError as error:  # pragma: no cover - a dependency of the package
        raise ProseError("pandoc is not installed: pip install pypandoc-binary") from error
    return pypandoc.get_pandoc_path()


def convert(sources: Sequence[str], to: str) -> list[str]:
    """Each source in format ``to`` (``gfm``, ``html`` or ``typst``), in one pandoc call."""
    if to not in WRITERS:
        raise ValueError(f"unknown prose format {to!r}")
    if not sources:
        return []
    for source in sources:
        if MARKER in source:
            raise ValueError("prose may not contain the block marker")
    text = f"\n\n{MARKER}\n\n".join(sources)
    command = [pandoc_path(), "--from", READER, "--to", WRITERS[to], "--wrap=none"]
    if to == "html":
        command.append("--mathml")
    try:
        done = subprocess.run(
            command, input=text.encode("utf-8"), capture_output=True, timeout=TIMEOUT_S
        )
    except (OSError, subprocess.TimeoutExpired) as error:
        raise ProseError(f"pandoc failed: {error}") from error
    if done.returncode != 0:
        message = done.stderr.decode("utf-8", "replace").strip()
        raise ProseError(f"pandoc failed: {message}")
    output = done.stdout.decode("utf-8")
    separator = {"gfm": MARKER, "html": f"<p>{MARKER}</p>", "typst": MARKER}[to]
    pieces = [piece.strip("\n") for piece in output.split(separator)]
    if len(pieces) != len(sources):
        raise ProseError("pandoc's output did not keep the blocks apart")
    return pieces


def rendered(sources: Sequence[str], to: str) -> dict[str, str]:
    """A map from each distinct source to its form in ``to``."""
    distinct = list(dict.fromkeys(sources))
    return dict(zip(distinct, convert(distinct, to), strict=True))

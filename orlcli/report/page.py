"""A docs page that is a run's report: a hand-written preamble, then the report, generated.

Everything above ``MARKER`` in the page is kept as written; everything below it is the
Markdown report of the run (``orl report --format md``), its links relative to the page.
``embedded`` gives the page as it should read, so a test can check that the committed
page is current; ``python -m orlcli.report.page PAGE RUN_DIR`` rewrites it.
"""

from __future__ import annotations

import sys
from pathlib import Path

#: The line after which a page is generated.
MARKER = "<!-- Generated from the run below: python -m orlcli.report.page PAGE RUN_DIR -->"


def embedded(page: Path | str, run_dir: Path | str) -> str:
    """The text ``page`` should have: its preamble, ``MARKER``, the report of ``run_dir``."""
    from orlcli.errors import ConfigError
    from orlcli.report import link_base
    from orlcli.report.reader import read_report
    from orlcli.report.templating import render_markdown

    page, run_dir = Path(page), Path(run_dir)
    text = page.read_text(encoding="utf-8")
    if MARKER not in text:
        raise ConfigError("page", f"a Markdown page with the line {MARKER}", str(page))
    preamble = text.split(MARKER, 1)[0]
    report = render_markdown(read_report(run_dir), link_base(run_dir, page.parent))
    return f"{preamble}{MARKER}\n\n{report}"


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m orlcli.report.page PAGE RUN_DIR", file=sys.stderr)
        return 2
    from orlcli.output import atomic

    page = Path(argv[0])
    atomic.write_text(page, embedded(page, argv[1]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""The Jinja2 environments of the HTML and Markdown reports, and their escaping.

HTML autoescapes every value. Markdown has no escaping of its own in Jinja2, so
its environment escapes every value on output (``finalize``) for GitHub-flavoured
Markdown; a filter marks the few values that must go out verbatim (code, link
targets), so forgetting a filter can only over-escape, never inject markup.
"""

from __future__ import annotations

import base64
import re
from functools import cache
from pathlib import Path
from typing import Any
from urllib.parse import quote

import jinja2
from markupsafe import Markup

#: ASCII punctuation that Markdown (CommonMark and GFM tables) may read as markup.
_INLINE = re.compile(r"([\\`*_\[\]<>|~$&!{}])")
#: What makes a paragraph a heading, list, quote or rule when it starts a line.
_LINE_START = re.compile(r"^(\s*)([#+\-=>]|\d+[.)])")


def markdown_text(value: Any) -> str:
    """``value`` as Markdown text that renders as itself (one line; markup characters escaped)."""
    text = " ".join(str(value).split())
    return _INLINE.sub(r"\\\1", text)


def _finalize(value: Any) -> Any:
    if isinstance(value, Markup):
        return value
    return markdown_text(value)


def _paragraph(value: Any) -> Markup:
    text = markdown_text(value)
    return Markup(_LINE_START.sub(lambda m: f"{m.group(1)}\\{m.group(2)}", text, count=1))


def _fenced(text: Any, language: str = "") -> Markup:
    """A fenced code block longer than any run of backticks inside ``text``."""
    body = str(text)
    runs = [len(run) for run in re.findall(r"`+", body)]
    fence = "`" * max(3, max(runs, default=0) + 1)
    return Markup(f"{fence}{language}\n{body}\n{fence}")


@cache
def _loader() -> jinja2.BaseLoader:
    return jinja2.FileSystemLoader(str(Path(__file__).parent / "templates"))


def markdown_environment(link_base: str) -> jinja2.Environment:
    """The Markdown environment; ``link_base`` is the run directory as seen from the file."""
    env = jinja2.Environment(
        loader=_loader(),
        autoescape=False,
        finalize=_finalize,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )

    def link(path: str) -> Markup:
        return Markup(quote(f"{link_base}{path}" if link_base else path))

    env.filters.update(verbatim=Markup, paragraph=_paragraph, fenced=_fenced, link=link)
    return env


def html_environment(run_dir: Path) -> jinja2.Environment:
    """The HTML environment; ``data_uri`` embeds a file of ``run_dir`` in the page."""
    env = jinja2.Environment(
        loader=_loader(),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )

    def data_uri(path: str, mime: str) -> str:
        encoded = base64.b64encode((run_dir / path).read_bytes()).decode("ascii")
        return f"data:{mime};base64,{encoded}"

    env.filters["data_uri"] = data_uri
    return env


def _prose(report: Any, to: str) -> dict[str, str]:
    from orlcli.report.prose import rendered

    return rendered([block.source for block in report.prose()], to)


def render_html(report: Any, run_dir: Path) -> str:
    """The report as one self-contained HTML page (figures as data URIs, math as MathML)."""
    template = html_environment(run_dir).get_template("report.html.j2")
    return template.render(report=report, prose=_prose(report, "html"))


def render_markdown(report: Any, link_base: str = "") -> str:
    """The report as GitHub-flavoured Markdown; figures are linked, relative to the file."""
    template = markdown_environment(link_base).get_template("report.md.j2")
    return template.render(report=report, prose=_prose(report, "gfm"))

"""The assignment's questions and the package's answers: text written once, with the run's numbers.

Each item of the assignment (1.1.1(a) to 3(iii)) has a file here, ``<slug>.md``: the
question restated, a line ``---``, then the answer. Both are Markdown with LaTeX math
(``$...$``, ``$$...$$``) and Jinja2 placeholders for the numbers, which the section
builders (``orlcli.report.sections``) take from the run's files. A value enters the
text escaped for Markdown; in math it must be a number (``| math`` refuses anything
else and writes ``1.2e-05`` as ``1.2 \\times 10^{-5}``). The derivations are the
package's, the same for every run; only the numbers and the sentences that depend on
them (a part that did not settle, a claim that failed) change.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from orlcli.report.model import MISSING, Prose, number

#: Where the answer files live (package data).
ANSWERS = Path(__file__).parent


@dataclass(frozen=True)
class Item:
    """One item of the assignment: its number as the assignment writes it, and a heading."""

    number: str
    slug: str
    title: str
    command: str  # the orl command whose run answers it

    @property
    def heading(self) -> str:
        return f"{self.number} {self.title}"


#: Every item of the assignment that asks for an answer, in the assignment's order.
ITEMS = (
    Item("1.1.1(a)", "1-1-1a", "The rank of aaᵀ", "gauss"),
    Item("1.1.1(b)", "1-1-1b", "a is an eigenvector of aaᵀ", "gauss"),
    Item("1.1.1(c)", "1-1-1c", "The variance that best explains one observation", "gauss"),
    Item("1.1.2(a)", "1-1-2a", "The sum of m standard normal vectors", "gauss"),
    Item("1.1.2(b)", "1-1-2b", "A weighted sum", "gauss"),
    Item("1.1.2(c)", "1-1-2c", "The rank of a sum of outer products", "gauss"),
    Item("1.2.1", "1-2-1", "The policy network", "neuroevo"),
    Item("1.2.2", "1-2-2", "With and without biases", "neuroevo"),
    Item("2(i)", "2-i", "CE-OPO on 4-state RiverSwim", "riverswim"),
    Item("2(ii)", "2-ii", "A uniformly random reward at the right bank", "riverswim"),
    Item("2(iii)", "2-iii", "Is there a meaningful difference?", "riverswim"),
    Item("3(i)", "3-i", "Shaping keeps the optimal policies", "shape"),
    Item("3(ii)", "3-ii", "The shaped optimal values, and the best potential", "shape"),
    Item("3(iii)", "3-iii", "The shaped reward of 6-state RiverSwim", "shape"),
)
BY_NUMBER = {item.number: item for item in ITEMS}

_NUMBER = re.compile(r"^-?(\d+(\.\d*)?|\.\d+)(e[+-]?\d+)?$")
_INLINE = re.compile(r"([\\`*_\[\]<>|~$&!{}#])")


def math(value: Any, digits: int = 4) -> str:
    """A number for use inside LaTeX math (``n/a`` for a missing one); anything else is refused."""
    text = value if isinstance(value, str) else number(value, digits)
    if text == MISSING:
        return r"\text{n/a}"
    if text in ("inf", "-inf"):
        return r"\infty" if text == "inf" else r"-\infty"
    if not _NUMBER.match(text):
        raise ValueError(f"not a number, cannot go into math: {text!r}")
    if "e" in text:
        mantissa, exponent = text.split("e")
        return rf"{mantissa} \times 10^{{{int(exponent)}}}"
    return text


def _escape(value: Any) -> Any:
    from markupsafe import Markup

    if isinstance(value, Markup):
        return value
    return _INLINE.sub(r"\\\1", " ".join(str(value).split()))


@cache
def _environment() -> Any:
    import jinja2
    from markupsafe import Markup

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(ANSWERS)),
        autoescape=False,
        finalize=_escape,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=False,
        lstrip_blocks=True,
    )
    env.filters["math"] = lambda value, digits=4: Markup(math(value, digits))
    env.filters["num"] = lambda value, digits=4: number(value, digits)
    return env


def _parts(slug: str) -> tuple[str, str]:
    env = _environment()
    source, _, _ = env.loader.get_source(env, f"{slug}.md")
    if "\n---\n" not in source:
        raise ValueError(f"{slug}.md: a question, a line ---, then the answer")
    question, answer = source.split("\n---\n", 1)
    return question.strip(), answer.strip()


def question(item: Item) -> Prose:
    """The item's question, restated in a line (no numbers of the run in it)."""
    return Prose(_parts(item.slug)[0])


def answer(item: Item, **values: Any) -> Prose:
    """The item's answer with the run's ``values`` filled in."""
    template = _environment().from_string(_parts(item.slug)[1])
    return Prose(template.render(**values).strip())

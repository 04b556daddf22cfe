"""What every section builder shares: titles, small block constructors, the settings table.

A builder takes the ``RunFiles`` of one command's directory and returns its
subsections. Every number comes from that directory's ``summary.json`` or CSVs.
"""

from __future__ import annotations

from typing import Any

from orlcli.report.model import MISSING, Block, Media, Quote, Section, Table, estimate, number
from orlcli.report.runfiles import SUMMARY, RunFiles, anchor

#: The heading of each command's report when it ran on its own.
TITLES = {
    "assignment": "the whole assignment",
    "gauss": "Facts about Gaussians",
    "neuroevo": "CMA-ES neuroevolution on CartPole",
    "riverswim": "Certainty-equivalence learning on RiverSwim",
    "shape": "Potential-based reward shaping",
    "doublepole": "Double-pole balancing (the paper's Table 1 and Figure 1)",
    "landscape": "The double-pole fitness landscape (the paper's Figure 2)",
    "paper": "Heidrich-Meisner & Igel (2008), Table 1 and Figures 1 and 2",
}


def title_of(command: str) -> str:
    return TITLES.get(command, "run report")


def part_title(name: str) -> str:
    """The assignment's heading of part ``name``, or the name of an unknown part."""
    from orlcli.experiments.assignment import PARTS

    return next((part.title for part in PARTS if part.name == name), name)


def make_section(title: str, *blocks: Block | None) -> Section:
    return Section(anchor(title), title, tuple(b for b in blocks if b is not None))


#: The most rows a table of the report shows (the file it comes from holds them all).
MAX_TABLE_ROWS = 60


def make_table(
    caption: str, header: list[str], rows: list[list[str]], source: str, kinds: str = ""
) -> Table:
    """A table; ``kinds`` has a letter per column, ``t`` for text (left) and ``n`` for numbers.

    By default the first column is text and the others numbers. A table of more than
    ``MAX_TABLE_ROWS`` rows shows its head, and its caption says how many rows the file
    holds: a report stays readable (and fast) whatever the size of the run.
    """
    kinds = kinds or "t" + "n" * (len(header) - 1)
    numeric = tuple(kind == "n" for kind in kinds)
    if len(rows) > MAX_TABLE_ROWS:
        caption = (
            f"{caption}. The first {MAX_TABLE_ROWS} of {len(rows)} rows; all of them are in "
            f"{source.split(':')[0]}"
        )
        rows = rows[:MAX_TABLE_ROWS]
    return Table(caption, tuple(header), tuple(tuple(r) for r in rows), numeric, source)


def source_of(run: RunFiles, key: str = "") -> str:
    return f"{run.rel(SUMMARY)}: results{'.' + key if key else ''}"


def quoted(run: RunFiles, text: Any, key: str) -> Quote | None:
    return Quote(text, source_of(run, key)) if isinstance(text, str) and text else None


def cell_text(value: str | None) -> str:
    """A CSV cell as table text (``true``/``false`` as yes/no)."""
    if value in ("true", "false"):
        return "yes" if value == "true" else "no"
    return number(value)


def ci_text(value: dict[str, Any] | None) -> str:
    if not isinstance(value, dict):
        return MISSING
    return estimate(value.get("estimate"), value.get("low"), value.get("high"))


# ----------------------------------------------------------------------------- any command


def generic(run: RunFiles) -> list[Section]:
    """A command without a builder: its scalar results and each CSV's size."""
    scalars = [
        [key, number(value)]
        for key, value in run.results.items()
        if value is None or isinstance(value, (bool, int, float, str))
    ]
    files = [
        [name, number(len(run.csv(name)))]
        for name in run.summary.get("files") or []
        if name.endswith(".csv") and run.has(name)
    ]
    return [
        make_section(
            "Results",
            make_table("Scalar results", ["result", "value"], scalars, source_of(run))
            if scalars
            else None,
            make_table("Tables written", ["file", "rows"], files, run.rel(SUMMARY))
            if files
            else None,
        )
    ]


def settings(run: RunFiles) -> Section:
    """The resolved options of the run (summary.json's ``config``), short values only."""
    rows = []
    for key, value in run.config.items():
        if (
            isinstance(value, list)
            and len(value) <= 12
            and all(v is None or isinstance(v, (bool, int, float, str)) for v in value)
        ):
            rows.append([key, ", ".join(number(v, 6) for v in value) or "(none)"])
        elif value is None or isinstance(value, (bool, int, float, str)):
            rows.append([key, number(value, 6)])
    return make_section(
        "Settings",
        make_table(
            "Every option as the run resolved it",
            ["option", "value"],
            rows,
            f"{run.rel(SUMMARY)}: config",
            "tt",
        ),
    )


def policy_media(run: RunFiles) -> Media | None:
    """The run's best policy, animated (HTML plays it; the PDF shows its filmstrip)."""
    caption = run.text("best_policy.txt") or "The best policy of the run, animated"
    return run.media("best_policy.gif", caption, still="best_policy_filmstrip.png")


def policy_animation(run: RunFiles) -> list[Section]:
    """A section holding the run's best policy, animated, if the run has one."""
    media = policy_media(run)
    return [] if media is None else [make_section("The best policy, animated", media)]


def item_section(
    number: str,
    values: dict[str, Any],
    evidence: list[Block | None],
    *,
    answer_blocks: tuple[Block, ...] = (),
) -> Section:
    """The section of one item of the assignment: its question, its answer, its evidence.

    ``values`` fill in the answer's text (``orlcli.report.answers``); ``answer_blocks``
    follow it (a code excerpt, say); ``evidence`` are the run's tables and figures.
    """
    from orlcli.report.answers import BY_NUMBER, answer, question

    item = BY_NUMBER[number]
    return Section(
        anchor(item.heading),
        item.heading,
        tuple(b for b in evidence if b is not None),
        item=item.number,
        question=question(item),
        answer=(answer(item, **values), *answer_blocks),
    )

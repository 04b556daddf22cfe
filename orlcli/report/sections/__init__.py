"""One section builder per command, each in its own module: what its run measured.

``BUILDERS`` maps a command to its builder; a command without one gets ``generic``.
The builders of the assignment's commands answer its questions item by item
(``orlcli.report.answers``); the others lay out tables and figures.
"""

from __future__ import annotations

from collections.abc import Callable

from orlcli.report.model import Section
from orlcli.report.runfiles import RunFiles
from orlcli.report.sections.common import generic, part_title, settings, title_of
from orlcli.report.sections.doublepole import doublepole
from orlcli.report.sections.gauss import gauss
from orlcli.report.sections.landscape import landscape
from orlcli.report.sections.neuroevo import neuroevo
from orlcli.report.sections.paper import paper
from orlcli.report.sections.riverswim import riverswim
from orlcli.report.sections.shape import shape

BUILDERS: dict[str, Callable[[RunFiles], list[Section]]] = {
    "gauss": gauss,
    "neuroevo": neuroevo,
    "riverswim": riverswim,
    "shape": shape,
    "doublepole": doublepole,
    "landscape": landscape,
    "paper": paper,
}

__all__ = ["BUILDERS", "generic", "part_title", "settings", "title_of"]

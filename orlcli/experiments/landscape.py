"""2-D slices of the double-pole fitness landscape (Figure 2 of Heidrich-Meisner & Igel 2008).

The fitness of a linear policy theta in R^6 is its episode length T (steps balanced,
at most ``max_steps``) in the deterministic double-pole task of the paper, in the
set-up of the authors' simulator (Shark's ``DoublePole``; ``orlcli.envs.doublepole``,
docs/paper.md "What was set up"). A slice (i, j) fixes every
coordinate at ``center`` except theta_i and theta_j (1-based, as the paper writes
theta_1..theta_6), which run over a G x G grid:

    theta_i = center_i + span_a * (p - h) / h,   p = 0..G-1, h = (G - 1) / 2
    theta_j = center_j + span_b * (q - h) / h,   q = 0..G-1

For odd G the middle offset is exactly 0.0, so the middle cell *is* the center,
bit for bit; that matters because the landscape is chaotic near theta* (a change
of a few 1e-9 already changes the count; docs/landscape.md). The paper's slices
are (2, 6) and (2, 5) around its theta*. Every cell is one episode of the compiled
kernel, evaluated in chunks of ``CHUNK`` policies; there is no randomness anywhere,
so two runs with the same config give identical arrays (``seed`` is only recorded).

Each slice's CSV has its own columns (``theta_<i>,theta_<j>,steps``), so its row type
is made per slice by ``cell_type``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, make_dataclass
from functools import cache
from typing import Any

import numpy as np

from orlcli.envs.doublepole import MAX_STEPS, N_STATE, THETA_STAR, episode_length, rollout_linear
from orlcli.errors import ConfigError
from orlcli.progress import SILENT, Progress
from orlcli.records import Table

#: The paper's two slices: (theta_2, theta_6) and (theta_2, theta_5).
PAPER_SLICES = ((2, 6), (2, 5))
#: Default half-width of both axes; chosen by looking (docs/landscape.md "Defaults").
DEFAULT_SPAN = 5.0
#: Most episodes one run may take (grid^2 x slices), about 1-6 minutes on one core.
MAX_EPISODES = 1_000_000
#: Policies per kernel call, so progress can be reported and memory stays small.
CHUNK = 4096
#: Largest accepted |coordinate| of the center and half-width: far outside any
#: useful policy, small enough that the force stays finite in float64.
MAX_ABS = 1e6


@dataclass(frozen=True)
class LandscapeConfig:
    """Options of ``orl landscape``."""

    center: tuple[float, ...] = THETA_STAR  # the point the slices go through (6 floats)
    slices: tuple[tuple[int, int], ...] = PAPER_SLICES  # (i, j) pairs, 1-based coordinates
    span: tuple[float, float] = (DEFAULT_SPAN, DEFAULT_SPAN)  # half-widths of the i and j axes
    grid: int = 201  # grid points per axis (odd puts the center exactly on a cell)
    max_steps: int = MAX_STEPS  # episode cap; a cell at this value balanced the whole episode
    seed: int = 0  # recorded like every command's; changes nothing (there is no randomness)

    def __post_init__(self) -> None:
        center = tuple(self.center)
        if len(center) != N_STATE or not all(
            isinstance(c, (int, float)) and math.isfinite(c) and abs(c) <= MAX_ABS for c in center
        ):
            raise ConfigError(
                "center", f"{N_STATE} finite numbers of size at most {MAX_ABS:g}", list(center)
            )
        object.__setattr__(self, "center", tuple(float(c) for c in center))
        if not self.slices:
            raise ConfigError("slice", "at least one pair i,j", "none")
        seen = set()
        for pair in self.slices:
            if len(pair) != 2 or not all(
                isinstance(k, int) and not isinstance(k, bool) for k in pair
            ):
                raise ConfigError("slice", "pairs of two integers i,j", pair)
            i, j = pair
            if not (1 <= i <= N_STATE and 1 <= j <= N_STATE):
                raise ConfigError("slice", f"coordinates from 1 to {N_STATE}", f"{i},{j}")
            if i == j:
                raise ConfigError("slice", "two different coordinates i,j", f"{i},{j}")
            if (i, j) in seen:
                raise ConfigError("slice", "each pair once", f"{i},{j} twice")
            seen.add((i, j))
        object.__setattr__(self, "slices", tuple((int(i), int(j)) for i, j in self.slices))
        span = tuple(self.span)
        if len(span) != 2 or not all(
            isinstance(s, (int, float)) and math.isfinite(s) and 0 < s <= MAX_ABS for s in span
        ):
            raise ConfigError(
                "span", f"one or two numbers above 0 and at most {MAX_ABS:g}", list(span)
            )
        object.__setattr__(self, "span", (float(span[0]), float(span[1])))
        largest = math.isqrt(MAX_EPISODES // len(self.slices))
        if isinstance(self.grid, bool) or not isinstance(self.grid, int):
            raise ConfigError("grid", "a whole number", self.grid)
        if not 2 <= self.grid <= largest:
            raise ConfigError(
                "grid",
                f"an integer from 2 to {largest} (grid^2 x {len(self.slices)} slices "
                f"<= {MAX_EPISODES} episodes)",
                self.grid,
            )
        if isinstance(self.max_steps, bool) or not 1 <= self.max_steps <= 100_000:
            raise ConfigError("max_steps", "an integer from 1 to 100000", self.max_steps)

    @property
    def episodes(self) -> int:
        """Episodes the run takes: one per grid cell of every slice."""
        return self.grid * self.grid * len(self.slices)

    @property
    def center_is_theta_star(self) -> bool:
        """Whether the slices go through the paper's theta* (the figure and table say so)."""
        return self.center == tuple(THETA_STAR)


@cache
def cell_type(i: int, j: int) -> type:
    """The row type of ``landscape_<i>_<j>.csv``: fields (columns) theta_<i>, theta_<j>, steps."""
    return make_dataclass(
        f"Cell_{i}_{j}",
        [(f"theta_{i}", float), (f"theta_{j}", float), ("steps", int)],
        frozen=True,
        slots=True,
    )


@dataclass(frozen=True)
class SliceResult:
    """One slice: ``steps[p, q]`` is the fitness at (theta_i, theta_j) = (a[p], b[q])."""

    i: int  # first varied coordinate, 1-based
    j: int  # second varied coordinate, 1-based
    a: np.ndarray  # (G,) values of theta_i
    b: np.ndarray  # (G,) values of theta_j
    steps: np.ndarray  # (G, G) int64 episode lengths
    center_steps: int  # fitness of the center itself (one separate episode)
    center_cell: int | None  # the grid cell's value at the center; None for an even grid

    @property
    def name(self) -> str:
        return f"landscape_{self.i}_{self.j}"

    def cells(self) -> list[Any]:
        """Rows of the slice's CSV (``cell_type(i, j)``), theta_i outer, theta_j inner."""
        row = cell_type(self.i, self.j)
        a = [float(x) for x in self.a]
        b = [float(x) for x in self.b]
        steps = self.steps.tolist()
        return [row(a[p], b[q], steps[p][q]) for p in range(len(a)) for q in range(len(b))]

    def table(self) -> Table:
        return Table(f"{self.name}.csv", cell_type(self.i, self.j), self.cells())

    def summary(self, max_steps: int) -> dict[str, Any]:
        """Summary numbers: share balancing the whole episode, plateaus, roughness."""
        flat = self.steps.ravel()
        values, counts = np.unique(flat, return_counts=True)
        mode = int(np.argmax(counts))
        # Roughness: share of neighbouring cell pairs (along either axis) whose
        # counts differ; near 0 on plateaus, near 1 where the landscape is chaotic.
        changes = np.count_nonzero(np.diff(self.steps, axis=0)) + np.count_nonzero(
            np.diff(self.steps, axis=1)
        )
        g = self.steps.shape[0]
        pairs = 2 * g * (g - 1)
        return {
            "slice": [self.i, self.j],
            "theta_i_range": [float(self.a[0]), float(self.a[-1])],
            "theta_j_range": [float(self.b[0]), float(self.b[-1])],
            "cells": int(flat.size),
            "success_fraction": float(np.mean(flat == max_steps)),
            "successes": int(np.count_nonzero(flat == max_steps)),
            "center_steps": self.center_steps,
            "center_cell": self.center_cell,
            "mean_steps": float(flat.mean()),
            "median_steps": float(np.median(flat)),
            "min_steps": int(flat.min()),
            "max_steps": int(flat.max()),
            "distinct_values": int(values.size),
            "largest_plateau_steps": int(values[mode]),
            "largest_plateau_fraction": float(counts[mode] / flat.size),
            "neighbour_change_fraction": float(changes / pairs),
        }


@dataclass(frozen=True)
class LandscapeResult:
    """Every slice of one run, in the order of ``config.slices``."""

    config: LandscapeConfig
    slices: tuple[SliceResult, ...]

    def tables(self) -> tuple[Table, ...]:
        """One CSV per slice, ``landscape_<i>_<j>.csv``, in the order of ``config.slices``."""
        return tuple(piece.table() for piece in self.slices)

    def results(self) -> dict[str, Any]:
        """summary.json ``results``: the summary numbers of each slice (arrays are in the CSVs)."""
        return {
            "center": list(self.config.center),
            "center_is_theta_star": self.config.center_is_theta_star,
            "episodes": self.config.episodes,
            "slices": [s.summary(self.config.max_steps) for s in self.slices],
        }


def axis_values(center: float, span: float, grid: int) -> np.ndarray:
    """The G values ``center + span * (p - h) / h``; the middle one is ``center`` for odd G."""
    h = (grid - 1) / 2.0
    return center + span * ((np.arange(grid, dtype=np.float64) - h) / h)


def slice_thetas(center: np.ndarray, i: int, j: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The (G_a * G_b, 6) policies of slice (i, j), row p*G_b + q at (a[p], b[q])."""
    thetas = np.tile(np.asarray(center, dtype=np.float64), (a.size * b.size, 1))
    thetas[:, i - 1] = np.repeat(a, b.size)
    thetas[:, j - 1] = np.tile(b, a.size)
    return thetas


def evaluate(thetas: np.ndarray, max_steps: int, progress: Progress = SILENT) -> np.ndarray:
    """Episode lengths of ``thetas`` in kernel calls of ``CHUNK`` policies each."""
    out = np.empty(thetas.shape[0], dtype=np.int64)
    for start in range(0, thetas.shape[0], CHUNK):
        stop = min(start + CHUNK, thetas.shape[0])
        out[start:stop] = rollout_linear(thetas[start:stop], max_steps)
        progress.advance(stop - start)
    return out


def run_landscape(
    config: LandscapeConfig, *, workers: int = 1, progress: Progress = SILENT
) -> LandscapeResult:
    """Evaluate every slice of ``config``; progress advances by one per episode.

    One process does it all (``workers`` is accepted for the common engine signature).
    """
    g = config.grid
    progress.start(f"{len(config.slices)} slices of {g}x{g} episodes", config.episodes)
    center = np.array(config.center, dtype=np.float64)
    center_steps = episode_length(center, config.max_steps)
    out = []
    for i, j in config.slices:
        a = axis_values(center[i - 1], config.span[0], g)
        b = axis_values(center[j - 1], config.span[1], g)
        steps = evaluate(slice_thetas(center, i, j, a, b), config.max_steps, progress)
        steps = steps.reshape(g, g)
        mid = g // 2
        out.append(
            SliceResult(
                i=i,
                j=j,
                a=a,
                b=b,
                steps=steps,
                center_steps=center_steps,
                center_cell=int(steps[mid, mid]) if g % 2 == 1 else None,
            )
        )
    return LandscapeResult(config, tuple(out))

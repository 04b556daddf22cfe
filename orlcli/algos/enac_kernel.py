"""A whole eNAC trial on the double pole in one compiled call, equal to the ask/tell loop.

``run_enac_trial`` gives, for the same start and noise generator, the trial that
``orlcli.algos.search.run_search`` over ``orlcli.algos.enac.EpisodicNAC`` and
``orlcli.experiments.doublepole.LinearPolicyEvaluator`` gives, bit for bit: the same
episodes, regressions, updates, best policy and curve, and the generator left in the
same state (tests/algos/test_doublepole_algos.py and
tests/experiments/test_doublepole_experiment.py hold the two side by side).

The noise. The evaluator draws ``MAX_STEPS`` standard normals for every stochastic
episode, although most episodes fail within a few steps, so drawing them is most of
the work. Here the generator's PCG64 state is read, advanced in compiled code and
written back: a normal is numpy's ziggurat (``random_standard_normal`` of
numpy/random/src/distributions, with numpy's tables, ``orlcli.algos.ziggurat``) fed by
PCG64 XSL-RR 128/64 (numpy's ``PCG64``), and a normal the episode never reads is drawn
only as far as needed to know how many raw draws it takes (one, unless the
ziggurat's fast path rejects). The raw draws themselves cannot be skipped, because
how many a normal takes depends on their values, so each stochastic episode still
costs its 1000 PCG64 steps.

The regression is ``orlcli.algos.linalg.lstsq`` with numpy's default ``rcond``
(eps * max(E, P + 1)), the function ``orlcli.algos.enac.natural_gradient`` calls: loops
in a fixed order instead of LAPACK's ``dgelsd``, whose OpenBLAS kernels depend on the
CPU, so that a trial is the same on every processor. Nothing in the trial calls BLAS
or LAPACK (tests/algos/test_linalg.py inspects the compiled code).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from orlcli.algos.linalg import default_rcond, lstsq
from orlcli.algos.ziggurat import (
    fi_double,
    ki_double,
    wi_double,
    ziggurat_nor_inv_r,
    ziggurat_nor_r,
)
from orlcli.envs.doublepole import (
    LANE_WIDTH,
    MAX_STEPS,
    N_STATE,
    SCALAR_TAIL,
    START_ARRAY,
    STATE_SCALE_ARRAY,
    episode_steps,
    force_of,
    lane_failed,
    padded_lanes,
    policy_output_scalars,
    step_lanes,
    step_scalars,
)

# ----------------------------------------------------------------------------- PCG64

#: numpy's PCG64 multiplier, 128 bits as (high, low).
_MUL_HI = np.uint64(0x2360ED051FC65DA4)
_MUL_LO = np.uint64(0x4385DF649FCCF645)
_MASK64 = (1 << 64) - 1
_MUL2 = 0x2360ED051FC65DA44385DF649FCCF645**2 % (1 << 128)  # two steps at once
_MUL2_HI = np.uint64(_MUL2 >> 64)
_MUL2_LO = np.uint64(_MUL2 & _MASK64)
_U0 = np.uint64(0)
_U1 = np.uint64(1)
_U8 = np.uint64(8)
_U9 = np.uint64(9)
_U11 = np.uint64(11)
_U58 = np.uint64(58)
_U63 = np.uint64(63)
_U64 = np.uint64(64)
_BYTE = np.uint64(0xFF)
_MANTISSA = np.uint64(0x000FFFFFFFFFFFFF)
_KI = np.asarray(ki_double, dtype=np.uint64)
_WI = np.asarray(wi_double, dtype=np.float64)
_FI = np.asarray(fi_double, dtype=np.float64)
_NOR_R = float(ziggurat_nor_r)
_NOR_INV_R = float(ziggurat_nor_inv_r)
_TO_UNIT = 1.0 / 9007199254740992.0


@intrinsic
def _mul_high(typingctx, a, b):
    """The high 64 bits of the 128-bit product of two uint64 (one ``mul`` on x86-64)."""
    if a != types.uint64 or b != types.uint64:
        return None

    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


@njit(cache=True, inline="always")
def _lcg(hi, lo, mul_hi, mul_lo, add_hi, add_lo):
    """(hi, lo) * mul + add, mod 2^128."""
    low = lo * mul_lo + add_lo
    carry = _U1 if low < add_lo else _U0
    return _mul_high(lo, mul_lo) + lo * mul_hi + hi * mul_lo + add_hi + carry, low


@njit(cache=True, inline="always")
def _xsl_rr(hi, lo):
    """PCG64's output of a state: the XSL-RR 128/64 permutation."""
    value = hi ^ lo
    rot = hi >> _U58
    return (value >> rot) | (value << ((_U64 - rot) & _U63))


@njit(cache=True)
def _next64(hi, lo, inc_hi, inc_lo):
    """One PCG64 step and its output (numpy's ``next_uint64``): (high, low, draw)."""
    hi, lo = _lcg(hi, lo, _MUL_HI, _MUL_LO, inc_hi, inc_lo)
    return hi, lo, _xsl_rr(hi, lo)


@njit(cache=True)
def _unit(r):
    """numpy's ``next_double`` of PCG64: the top 53 bits of a raw draw, in [0, 1)."""
    return float(r >> _U11) * _TO_UNIT


# ----------------------------------------------------------------------------- the normals
#
# The generator's state is two uint64 words passed in and returned, not an array:
# numba reference-counts arrays around calls, which costs more than a draw.


@njit(cache=True)
def _normal(hi, lo, inc_hi, inc_lo):
    """numpy's ``random_standard_normal``: (state high, state low, value)."""
    while True:
        hi, lo, r = _next64(hi, lo, inc_hi, inc_lo)
        idx = r & _BYTE
        r >>= _U8
        rabs = (r >> _U1) & _MANTISSA
        x = float(rabs) * _WI[idx]
        if r & _U1:
            x = -x
        if rabs < _KI[idx]:
            return hi, lo, x
        if idx == _U0:
            while True:
                hi, lo, u = _next64(hi, lo, inc_hi, inc_lo)
                xx = -_NOR_INV_R * math.log1p(-_unit(u))
                hi, lo, u = _next64(hi, lo, inc_hi, inc_lo)
                yy = -math.log1p(-_unit(u))
                if yy + yy > xx * xx:
                    if (rabs >> _U8) & _U1:
                        return hi, lo, -(_NOR_R + xx)
                    return hi, lo, _NOR_R + xx
        else:
            hi, lo, u = _next64(hi, lo, inc_hi, inc_lo)
            if (_FI[idx - _U1] - _FI[idx]) * _unit(u) + _FI[idx] < math.exp(-0.5 * x * x):
                return hi, lo, x


@njit(cache=True)
def _fast_path(r):
    """Whether the ziggurat accepts raw draw ``r`` at once (all but about 1.5% of draws)."""
    return ((r >> _U9) & _MANTISSA) < _KI[r & _BYTE]


def _jump_tables(block: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M^j and 1 + M + ... + M^(j-1) mod 2^128 for j = 1..block, as (high, low) words.

    j PCG64 steps from state s give M^j s + inc (1 + M + ... + M^(j-1)).
    """
    mul = (int(_MUL_HI) << 64) | int(_MUL_LO)
    power, series = 1, 0
    words: list[tuple[int, int]] = []
    for _ in range(block):
        power, series = power * mul % (1 << 128), (series * mul + 1) % (1 << 128)
        words.append((power, series))
    hi = [np.uint64(v >> 64) for v, _ in words], [np.uint64(g >> 64) for _, g in words]
    lo = [np.uint64(v & _MASK64) for v, _ in words], [np.uint64(g & _MASK64) for _, g in words]
    return (
        np.array(hi[0], dtype=np.uint64),
        np.array(lo[0], dtype=np.uint64),
        np.array(hi[1], dtype=np.uint64),
        np.array(lo[1], dtype=np.uint64),
    )


#: Draws tested at once when skipping: a block the fast path accepts is one jump.
_BLOCK = 16
_POWER_HI, _POWER_LO, _SERIES_HI, _SERIES_LO = _jump_tables(_BLOCK)


@njit(cache=True)
def _skip(hi, lo, inc_hi, inc_lo, count):
    """The state after ``count`` normals, without their values.

    The next ``_BLOCK`` draws are each computed straight from the state by a jump (no
    draw waits on the one before, so the processor overlaps them) until one the
    ziggurat's fast path rejects. The draws before it are one normal each; the
    rejected one goes through the full sampler, which may take more draws.
    """
    add_hi = np.empty(_BLOCK, dtype=np.uint64)
    add_lo = np.empty(_BLOCK, dtype=np.uint64)
    for j in range(_BLOCK):
        add_hi[j], add_lo[j] = _lcg(inc_hi, inc_lo, _SERIES_HI[j], _SERIES_LO[j], _U0, _U0)
    while count > 0:
        block = min(count, _BLOCK)
        accepted = block
        for j in range(block):
            s_hi, s_lo = _lcg(hi, lo, _POWER_HI[j], _POWER_LO[j], add_hi[j], add_lo[j])
            if not _fast_path(_xsl_rr(s_hi, s_lo)):
                accepted = j
                break
        if accepted > 0:
            j = accepted - 1
            hi, lo = _lcg(hi, lo, _POWER_HI[j], _POWER_LO[j], add_hi[j], add_lo[j])
            count -= accepted
        if accepted < block:
            hi, lo, _x = _normal(hi, lo, inc_hi, inc_lo)
            count -= 1
    return hi, lo


def _words(rng: np.random.Generator) -> tuple[np.uint64, np.uint64, np.uint64, np.uint64]:
    """(state high, state low, increment high, increment low) of a PCG64 generator."""
    state = rng.bit_generator.state
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"the noise generator must be PCG64, got {state.get('bit_generator')}")
    s, inc = int(state["state"]["state"]), int(state["state"]["inc"])
    return (
        np.uint64(s >> 64),
        np.uint64(s & _MASK64),
        np.uint64(inc >> 64),
        np.uint64(inc & _MASK64),
    )


def _set_state(rng: np.random.Generator, hi: np.uint64, lo: np.uint64) -> None:
    """Set a PCG64 generator's 128-bit state (its increment and buffered word unchanged)."""
    state = rng.bit_generator.state
    state["state"]["state"] = (int(hi) << 64) | int(lo)
    rng.bit_generator.state = state


# ----------------------------------------------------------------------------- the trial


@njit(cache=True)
def _noisy_episode(theta, sigma, start, grads, row, hi, lo, inc_hi, inc_lo):
    """One episode of N(s_n . theta, sigma), its gradient sum into ``grads[row]``.

    The arithmetic is ``orlcli.envs.doublepole._stochastic_batch``'s, step for step; all
    ``MAX_STEPS`` normals of the episode are drawn, read or not, as the evaluator draws
    them. Returns (length, state high, state low).
    """
    y0, y1, y2, y3, y4, y5 = start[0], start[1], start[2], start[3], start[4], start[5]
    zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    length, g, hi, lo = _noisy_steps(
        theta, sigma, (y0, y1, y2, y3, y4, y5), zero, 0, hi, lo, inc_hi, inc_lo
    )
    hi, lo = _skip(hi, lo, inc_hi, inc_lo, MAX_STEPS - length)
    for i in range(N_STATE + 1):
        grads[row, i] = g[i]
    return length, hi, lo


@njit(cache=True)
def _noisy_steps(theta, sigma, y, g, done, hi, lo, inc_hi, inc_lo):
    """The rest of an episode at state ``y`` (6-tuple) after ``done`` steps, with gradient
    sums ``g`` (7-tuple) so far: (length, gradient sums, state high, state low), the
    generator having drawn the normals of the steps taken."""
    y0, y1, y2, y3, y4, y5 = y
    g0, g1, g2, g3, g4, g5, g6 = g
    length = MAX_STEPS
    for t in range(done, MAX_STEPS):
        hi, lo, eps = _normal(hi, lo, inc_hi, inc_lo)
        g0 += eps / sigma * (y0 / STATE_SCALE_ARRAY[0])
        g1 += eps / sigma * (y1 / STATE_SCALE_ARRAY[1])
        g2 += eps / sigma * (y2 / STATE_SCALE_ARRAY[2])
        g3 += eps / sigma * (y3 / STATE_SCALE_ARRAY[3])
        g4 += eps / sigma * (y4 / STATE_SCALE_ARRAY[4])
        g5 += eps / sigma * (y5 / STATE_SCALE_ARRAY[5])
        g6 += (eps * eps - 1.0) / sigma
        a = policy_output_scalars(theta, y0, y1, y2, y3, y4, y5) + sigma * eps
        y0, y1, y2, y3, y4, y5, failed = step_scalars(force_of(a), y0, y1, y2, y3, y4, y5)
        if failed:
            length = t + 1
            break
    return length, (g0, g1, g2, g3, g4, g5, g6), hi, lo


@njit(cache=True)
def _noisy_episodes_lanes(theta, sigma, start, count, grads, lengths, hi, lo, inc_hi, inc_lo):
    """``count`` consecutive ``_noisy_episode`` calls, their episodes advanced together.

    Episode e's normals start where episode e - 1's ``MAX_STEPS`` normals end, so a
    first pass finds each episode's generator state by skipping; then every episode
    steps at once, drawing its own normals, through the vectorised
    ``orlcli.envs.doublepole.step_lanes``; the last ``SCALAR_TAIL`` finish one at a
    time. Returns the state after all the episodes, and fills ``grads[:count]`` and
    ``lengths[:count]`` as the calls would.
    """
    lane_hi = np.empty(count, dtype=np.uint64)
    lane_lo = np.empty(count, dtype=np.uint64)
    for e in range(count):
        lane_hi[e] = hi
        lane_lo[e] = lo
        hi, lo = _skip(hi, lo, inc_hi, inc_lo, MAX_STEPS)
    n = count
    ids = np.arange(n)
    width = padded_lanes(n, n + LANE_WIDTH)
    y = np.empty((N_STATE, width))
    for i in range(N_STATE):
        y[i, :] = start[i]
    g = np.zeros((N_STATE + 1, width))
    w = np.empty((N_STATE, width))
    z = np.empty((N_STATE, width))
    eps = np.zeros(width)
    force = np.zeros(width)
    exact = np.empty(width, dtype=np.bool_)
    t = 0
    while n > SCALAR_TAIL:
        for j in range(n):
            lane_hi[j], lane_lo[j], eps[j] = _normal(lane_hi[j], lane_lo[j], inc_hi, inc_lo)
        for j in range(padded_lanes(n, width)):
            y0, y1, y2, y3, y4, y5 = y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j]
            x = eps[j]
            g[0, j] += x / sigma * (y0 / STATE_SCALE_ARRAY[0])
            g[1, j] += x / sigma * (y1 / STATE_SCALE_ARRAY[1])
            g[2, j] += x / sigma * (y2 / STATE_SCALE_ARRAY[2])
            g[3, j] += x / sigma * (y3 / STATE_SCALE_ARRAY[3])
            g[4, j] += x / sigma * (y4 / STATE_SCALE_ARRAY[4])
            g[5, j] += x / sigma * (y5 / STATE_SCALE_ARRAY[5])
            g[6, j] += (x * x - 1.0) / sigma
            force[j] = force_of(policy_output_scalars(theta, y0, y1, y2, y3, y4, y5) + sigma * x)
        step_lanes(n, force, y, w, z, exact)
        t += 1
        kept = 0
        for j in range(n):
            if t == MAX_STEPS or lane_failed(z, j):
                lengths[ids[j]] = t
                grads[ids[j], :] = g[:, j]
                continue
            ids[kept] = ids[j]
            lane_hi[kept] = lane_hi[j]
            lane_lo[kept] = lane_lo[j]
            for i in range(N_STATE):
                y[i, kept] = z[i, j]
            for i in range(N_STATE + 1):
                g[i, kept] = g[i, j]
            kept += 1
        n = kept
    for j in range(n):
        y_j = (y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j])
        g_j = (g[0, j], g[1, j], g[2, j], g[3, j], g[4, j], g[5, j], g[6, j])
        length, g_j, _hi, _lo = _noisy_steps(
            theta, sigma, y_j, g_j, t, lane_hi[j], lane_lo[j], inc_hi, inc_lo
        )
        lengths[ids[j]] = length
        for i in range(N_STATE + 1):
            grads[ids[j], i] = g_j[i]
    return hi, lo


@njit(cache=True)
def _all_finite(a):
    for v in a.flat:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _keep_best(steps, evaluations, best, theta, theta_best, curve, points):
    """After an episode of ``steps``: a new best is kept with its policy and added to the
    best-so-far curve (at ``evaluations``). Returns the best and the curve's length."""
    if steps > best:
        best = steps
        theta_best[:] = theta
        curve[points, 0] = evaluations
        curve[points, 1] = steps
        points += 1
    return best, points


@njit(cache=True)
def _trial(
    theta0, sigma0, alpha, episodes, budget, sigma_floor, start, hi, lo, inc_hi, inc_lo, vectorised
):
    """The trial loop of ``run_search`` over ``EpisodicNAC``; see ``run_enac_trial``."""
    n_param = N_STATE + 1
    theta = theta0.copy()
    sigma = sigma0
    grads = np.zeros((episodes, n_param))
    lengths = np.empty(episodes, dtype=np.int64)
    returns = np.empty(episodes)
    design = np.ones((episodes, n_param + 1))
    rcond = default_rcond(episodes, n_param + 1)
    theta_best = theta.copy()
    best = 0
    curve = np.empty((MAX_STEPS + 1, 2), dtype=np.int64)
    points = 0
    evaluations = 0
    skipped = 0
    updates = 0
    solved = False
    while True:
        remaining = budget - evaluations
        full = 1 + episodes <= remaining
        stochastic = episodes if full else remaining - 1
        # Row 0 of the population: the deterministic policy (sigma = 0), the fitness.
        steps = episode_steps(theta, start, MAX_STEPS)
        evaluations += 1
        best, points = _keep_best(steps, evaluations, best, theta, theta_best, curve, points)
        if steps >= MAX_STEPS:
            solved = True
            hi, lo = _skip(hi, lo, inc_hi, inc_lo, stochastic * MAX_STEPS)
            break
        if vectorised:
            hi, lo = _noisy_episodes_lanes(
                theta, sigma, start, stochastic, grads, lengths, hi, lo, inc_hi, inc_lo
            )
        for e in range(stochastic):
            if vectorised:
                steps = lengths[e]
            else:
                steps, hi, lo = _noisy_episode(
                    theta, sigma, start, grads, e, hi, lo, inc_hi, inc_lo
                )
            evaluations += 1
            returns[e] = steps
            best, points = _keep_best(steps, evaluations, best, theta, theta_best, curve, points)
            if steps >= MAX_STEPS:
                solved = True
                if not vectorised:
                    hi, lo = _skip(hi, lo, inc_hi, inc_lo, (stochastic - e - 1) * MAX_STEPS)
                break
        if solved or not full or evaluations >= budget:
            break
        # EpisodicNAC.tell: regress the returns on [grad sums, 1]; skip a non-finite update.
        if not _all_finite(grads):
            skipped += 1
            continue
        design[:, :n_param] = grads
        v = lstsq(design, returns, rcond)
        new_theta = theta + alpha * v[:N_STATE]
        new_sigma = sigma + alpha * v[N_STATE]
        if not (_all_finite(new_theta) and math.isfinite(new_sigma)):
            skipped += 1
            continue
        theta = new_theta
        sigma = new_sigma if new_sigma >= sigma_floor else sigma_floor
        updates += 1
    return solved, evaluations, best, theta_best, curve[:points].copy(), skipped, updates, hi, lo


@dataclass(frozen=True)
class EnacTrial:
    """A finished eNAC trial, as ``run_search`` over ``EpisodicNAC`` would report it."""

    solved: bool
    episodes: int  # up to and including the solving one, or the budget
    best_steps: int
    theta_best: tuple[float, ...]  # the solving policy, or the best seen (first on ties)
    curve: tuple[tuple[int, int], ...]  # (episode, best steps so far) where the best rose
    skipped_updates: int
    updates: int

    @property
    def stop_reason(self) -> str:
        return "solved" if self.solved else "budget"


def run_enac_trial(
    theta0: np.ndarray,
    sigma0: float,
    alpha: float,
    episodes: int,
    budget: int,
    noise_rng: np.random.Generator,
    sigma_floor: float = 1e-6,
    vectorised: bool = True,
) -> EnacTrial:
    """One eNAC trial on the double pole from the default start state, in one compiled call.

    Each update runs the deterministic policy once and ``episodes`` stochastic episodes
    (each counts against ``budget``); the trial stops at the first 1000-step episode or
    when the budget is spent. ``noise_rng`` (PCG64) is advanced as the evaluator would.
    ``vectorised`` runs each update's stochastic episodes together: the same trial,
    faster.
    """
    theta = np.array(theta0, dtype=np.float64)
    if theta.shape != (N_STATE,):
        raise ValueError(f"theta0 must have shape ({N_STATE},), got {theta.shape}")
    if not (math.isfinite(sigma0) and sigma0 > 0):
        raise ValueError("sigma0 must be a finite number > 0")
    if episodes < N_STATE + 2:
        raise ValueError(f"episodes must be at least {N_STATE + 2} (n + 1 with sigma)")
    if budget < 1:
        raise ValueError("budget must be at least 1")
    if not (math.isfinite(sigma_floor) and sigma_floor > 0):
        raise ValueError("sigma_floor must be a finite number > 0")
    hi, lo, inc_hi, inc_lo = _words(noise_rng)
    solved, evaluations, best, theta_best, curve, skipped, updates, hi, lo = _trial(
        theta,
        float(sigma0),
        float(alpha),
        int(episodes),
        int(budget),
        float(sigma_floor),
        START_ARRAY,
        hi,
        lo,
        inc_hi,
        inc_lo,
        bool(vectorised),
    )
    _set_state(noise_rng, hi, lo)
    return EnacTrial(
        solved=bool(solved),
        episodes=int(evaluations),
        best_steps=int(best),
        theta_best=tuple(float(v) for v in theta_best),
        curve=tuple((int(e), int(b)) for e, b in curve),
        skipped_updates=int(skipped),
        updates=int(updates),
    )

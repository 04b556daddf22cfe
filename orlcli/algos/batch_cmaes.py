"""CMA-ES for many independent trials in lockstep: pycma's algorithm without the active update.

``BatchCMAES`` holds the state of ``T`` independent CMA-ES runs as arrays (means
(T, n), covariance matrices (T, n, n), ...) and advances them together: one ``ask``
samples every trial's population, one ``tell`` updates every trial, and the
eigendecompositions are batched. It is the algorithm of pycma's
``CMAEvolutionStrategy`` with ``CMA_active=False`` (the CMA-ES of Shark 2.3, which
the paper ran), at pycma's defaults otherwise, step for step:

- constants from pycma's own parameter code at run time (``pycma_parameters``):
  the recombination weights, mu_eff, c_c, c_1, c_mu, c_sigma, d_sigma and E||N(0, I)||;
- sampling ``x = m + sigma * B (D z)`` with the eigendecomposition ``C = B D^2 B^T``
  renewed before each generation's draws (pycma's lazy update gap is below one
  generation here) and pycma's initial ``C = diag(exp(1e-4 i / n))``;
- ``p_sigma``, ``h_sigma``, ``p_c``, the rank-one and rank-mu update of ``C``, and
  cumulative step-size adaptation with its change of log sigma clipped to [-1, 1];
- a candidate outside the box [-bound, bound]^n is redrawn, as ``BoxedCMAES`` does
  with pycma's ``ask(1)``; after ``max_redraws`` redraws all outside, the last draw is
  clipped into the box (a counted *fallback*) and, being unknown to the sampler,
  enters the update with its Mahalanobis length clipped at sqrt(n) + 2n / (n + 2),
  as pycma's ``repair_genotype`` does;
- pycma's changes of representation when C becomes ill-conditioned (``_alleviate``;
  on the double pole most unsolved trials reach condition 1e12).

Every trial draws its standard normals from its own generator, in the order pycma
draws them through ``BoxedCMAES`` (a generation's lambda vectors, then each redraw
in candidate order), and no operation mixes trials, so a trial's search depends on
its seed alone, not on which trials share its batch. Ties in fitness are ranked by
candidate order. pycma's termination criteria and its active update are not
implemented; ``orlcli.algos.cmaes.BoxedCMAES`` (pycma itself) has them.

Nor does a trial depend on the CPU: the eigendecompositions, every product and sum
over a vector, the powers and ``exp`` are ``orlcli.algos.linalg``'s loops, in a fixed
order (numpy's would call OpenBLAS or SIMD code chosen per processor), and everything
else is elementwise IEEE arithmetic. The eigendecomposition is Jacobi's, not LAPACK's
``dsyevd`` as in pycma, so an eigenvector may have the other sign than pycma's (B D z
then is another sample of the same distribution), and rounding differs: the trials
follow pycma's equations but not its bits.

``run_lockstep`` is ``orlcli.algos.search.run_search``'s trial protocol for the whole
batch: each trial stops at its first solving candidate (in candidate order) or at
its budget (the last generation cut to fit), every candidate of every running trial
scored in one call of the evaluator.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np

from orlcli.algos.linalg import (
    eigh,
    eigh_batch,
    exp,
    exp_array,
    matvec,
    matvec_batch,
    matvec_t,
    matvec_t_batch,
    powi_array,
    scaled_gram,
    squared_norms,
    weighted_outer_sum_batch,
    weighted_sum_batch,
)
from orlcli.errors import RunError

#: Normal vectors drawn per trial and generator call (about 40 generations of 6).
BLOCK = 256


@dataclass(frozen=True)
class Parameters:
    """The strategy parameters of pycma's CMA-ES for (n, lambda) with CMA_active=False."""

    n: int
    popsize: int
    mu: int
    weights: np.ndarray  # (mu,) positive recombination weights, summing to 1
    mueff: float
    cc: float  # cumulation of p_c
    c1: float  # rank-one learning rate
    cmu: float  # rank-mu learning rate
    cs: float  # cumulation of p_sigma
    damps: float  # d_sigma
    chi_n: float  # E||N(0, I_n)||, pycma's approximation
    c0_diagonal: np.ndarray  # (n,) the initial C's diagonal
    max_log_step: float  # |change of log sigma| per generation is at most this

    @property
    def hsig_threshold(self) -> float:
        """h_sigma is 1 while ||p_sigma||^2 / (n (1 - (1 - c_s)^(2g))) - 1 is below this."""
        return 1 + 4 / (self.n + 1)  # pycma's CMAAdaptSigmaBase.hsig

    @property
    def repair_length(self) -> float:
        """Mahalanobis length at which pycma clips a solution it did not sample."""
        return math.sqrt(self.n) + 2 * self.n / (self.n + 2)  # pycma's repair_genotype

    @property
    def flat_factor(self) -> float:
        """purecmaes.m's sigma increase after a flat generation, exp(0.2 + c_sigma / d_sigma)."""
        return exp(0.2 + self.cs / self.damps)


@cache
def pycma_parameters(n: int, popsize: int) -> Parameters:
    """pycma's parameters with CMA_active=False, read from a pycma instance.

    Also checks that the instance runs the variant transcribed here (full covariance,
    no mirrors, CSA, eigendecomposition every generation), so a pycma release that
    changes a default fails loudly instead of silently running something else. The
    initial C's diagonal, exp(1e-4 i / n), is computed with ``linalg.exp`` (pycma's
    comes from numpy's ``exp``, which depends on the CPU) and checked against pycma's.
    """
    import cma
    from cma.sigma_adaptation import CMAAdaptSigmaCSA
    from cma.utilities.math import Mh

    from orlcli.algos.cmaes import CMAES

    es = CMAES(np.zeros(n), 1.0, seed=0, popsize=popsize, options={"CMA_active": False}).es
    sp, opts, csa = es.sp, es.opts, es.adapt_sigma
    weights = np.asarray(sp.weights, dtype=np.float64)
    sampler = es.sm.parameters(mueff=sp.weights.mueff, lam=sp.weights.lambda_)
    c0_diagonal = exp_array((1e-4 / n) * np.arange(n, dtype=np.float64))
    checks = {
        "popsize": sp.popsize == popsize,
        "no negative weights": bool(np.all(weights[sp.weights.mu :] == 0)),
        "weights sum to 1": abs(weights.sum() - 1) < 1e-12,
        "no mirrors": sp.lam_mirr == 0,
        "full covariance": isinstance(es.sm, cma.sampler.GaussFullSampler),
        "not diagonal": not opts["CMA_diagonal"] and not opts["CMA_diagonal_decoding"],
        "eigendecomposition every generation": es.sm.lazy_update_gap < 1,
        "CSA": isinstance(csa, CMAAdaptSigmaCSA) and not es.mean_shift_samples,
        "CSA by length": not opts["CSA_squared"] and opts["CSA_clip_length_value"] is None,
        "CSA on p_sigma": not opts["CSA_invariant_path"],
        "symmetric CSA damping": opts["CSA_dampfac"] == 1 and csa.dampdown_fac == 1,
        "unit learning-rate factors": opts["CMA_on"] == opts["CMA_rankone"] == 1,
        "unit rank-mu factor": opts["CMA_rankmu"] == 1 and sp.cmean == 1,
        "no coordinate scaling": bool(np.all(np.asarray(es.sigma_vec.scaling) == 1)),
        "initial C": bool(np.allclose(es.sm.C, np.diag(c0_diagonal), rtol=4e-16, atol=0)),
    }
    failed = [name for name, ok in checks.items() if not ok]
    if failed:
        raise RunError(f"pycma {cma.__version__} differs from the batched CMA-ES: {failed}")
    return Parameters(
        n=n,
        popsize=popsize,
        mu=int(sp.weights.mu),
        weights=weights[: sp.weights.mu].copy(),
        mueff=float(sp.weights.mueff),
        cc=float(sp.cc),
        c1=float(sampler["c1"]),
        cmu=float(sampler["cmu"]),
        cs=float(csa.cs),
        damps=float(csa.damps),
        chi_n=float(Mh.chiN(n)),
        c0_diagonal=c0_diagonal,
        max_log_step=float(csa.max_delta_log_sigma),
    )


class NormalStreams:
    """One stream of standard-normal n-vectors per trial, drawn ``BLOCK`` vectors at a time.

    Reading a stream in pieces gives the same vectors as drawing them one call at a
    time from the trial's generator (numpy fills arrays in draw order).
    """

    def __init__(self, generators: Sequence[np.random.Generator], n: int) -> None:
        self.generators = list(generators)
        self.n = n
        self.buffer = np.stack([g.standard_normal((BLOCK, n)) for g in self.generators])
        self.position = np.zeros(len(self.generators), dtype=np.int64)

    def peek(self, rows: np.ndarray, count: int) -> np.ndarray:
        """The next ``count`` vectors of each stream in ``rows``, (len(rows), count, n)."""
        size = self.buffer.shape[1]
        if count > size:  # a longer buffer for every stream
            self._refill(np.arange(len(self.generators)), count)
        else:
            short = rows[self.position[rows] + count > size]
            if short.size:
                self._refill(short, size)
        index = self.position[rows][:, None] + np.arange(count)
        return self.buffer[rows[:, None], index]

    def _refill(self, rows: np.ndarray, size: int) -> None:
        """Move each row's unread vectors to the front and continue its stream up to ``size``."""
        old = self.buffer
        if size > old.shape[1]:
            self.buffer = np.empty((len(self.generators), size, self.n))
        for r in rows:
            left = old[r, self.position[r] :].copy()
            self.buffer[r, : len(left)] = left
            self.buffer[r, len(left) :] = self.generators[r].standard_normal(
                (size - len(left), self.n)
            )
            self.position[r] = 0

    def advance(self, rows: np.ndarray, counts: np.ndarray | int) -> None:
        self.position[rows] += counts

    def keep(self, rows: np.ndarray) -> None:
        self.generators = [self.generators[r] for r in rows]
        self.buffer = self.buffer[rows]
        self.position = self.position[rows]


class BatchCMAES:
    """``T`` independent boxed CMA-ES runs from ``x0`` with step size ``sigma0``, in lockstep.

    ``generators[t]`` is trial t's generator (pass the generator ``BoxedCMAES`` would
    build from the same seed to draw the same normals). ``ask`` returns (T, lambda, n)
    candidates, all inside the box; ``tell`` takes their fitness (T, lambda), to be
    minimised. ``keep(rows)`` drops every other trial (those finished). The counters
    ``redraws``, ``fallbacks`` and ``flat_generations`` are per trial, as in
    ``BoxedCMAES``; ``flat_sigma_increase`` is its purecmaes.m rule.

    The state is public, per trial: the mean, sigma, C with its last eigendecomposition
    B, D, the paths pc and ps, and pycma's representation of the search space: a
    candidate is ``x = A g`` for the genotype ``g = m + sigma * s * (B (D z))``, with a
    coordinate ``scaling`` s and a ``transform`` A that stay 1 and I until C is
    ill-conditioned (see ``_alleviate``).
    """

    def __init__(
        self,
        x0: np.ndarray,
        sigma0: float,
        generators: Sequence[np.random.Generator],
        bound: float,
        max_redraws: int,
        popsize: int,
        flat_sigma_increase: bool = False,
    ) -> None:
        x0 = np.asarray(x0, dtype=np.float64)
        n, t = x0.size, len(generators)
        self.p = pycma_parameters(n, popsize)
        self.bound = float(bound)
        self.max_redraws = int(max_redraws)
        self.flat_sigma_increase = flat_sigma_increase
        self.streams = NormalStreams(generators, n)
        self.mean = np.tile(x0, (t, 1))
        self.sigma = np.full(t, float(sigma0))
        self.C = np.tile(np.diag(self.p.c0_diagonal), (t, 1, 1))
        self.B = np.tile(np.eye(n), (t, 1, 1))
        self.D = np.tile(np.sqrt(self.p.c0_diagonal), (t, 1))  # C_0 is diagonal: no eigh yet
        self.pc = np.zeros((t, n))
        self.ps = np.zeros((t, n))
        self.scaling = np.ones((t, n))
        self.transform = np.tile(np.eye(n), (t, 1, 1))
        self.transform_inverse = np.tile(np.eye(n), (t, 1, 1))
        self.transformed = np.zeros(t, dtype=bool)
        self.stale = np.zeros(t, dtype=bool)  # C changed since B, D were computed
        self.iterations = np.zeros(t, dtype=np.int64)  # generations told
        self.redraws = np.zeros(t, dtype=np.int64)
        self.fallbacks = np.zeros(t, dtype=np.int64)
        self.flat_generations = np.zeros(t, dtype=np.int64)
        self._asked: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    #: Per-trial state arrays (``keep`` selects rows of each).
    STATE = (
        "mean", "sigma", "C", "B", "D", "pc", "ps", "scaling", "transform", "transform_inverse",
        "transformed", "stale", "iterations", "redraws", "fallbacks", "flat_generations",
    )  # fmt: skip

    @property
    def trials(self) -> int:
        return len(self.sigma)

    @property
    def popsize(self) -> int:
        return self.p.popsize

    def _decompose(self, rows: np.ndarray) -> None:
        """B, D of the rows' symmetrised C, as pycma's GaussFullSampler._decompose_C.

        ``linalg.eigh_batch``: Jacobi's method, eigenvalues ascending, each eigenvector
        signed so that its entry of largest magnitude is positive.
        """
        if not rows.size:
            return
        c = (self.C[rows] + np.swapaxes(self.C[rows], 1, 2)) / 2
        if not np.all(np.isfinite(c)):
            raise RunError("a CMA-ES covariance matrix is not finite")
        old_d = self.D[rows]
        values, vectors = eigh_batch(c)
        for k in np.flatnonzero(values.min(axis=1) <= 0):
            # pycma: add the smallest old eigenvalue to the diagonal and retry, with the
            # old eigenvalues raised by as much, so the shift doubles each time
            squared = old_d[k] * old_d[k]
            while True:
                shift = squared.min()
                c[k] += shift * np.eye(self.p.n)
                squared = squared + shift
                values[k], vectors[k] = eigh(c[k])
                if values[k].min() > 0:
                    break
        self.C[rows], self.B[rows], self.D[rows] = c, vectors, np.sqrt(values)
        self.stale[rows] = False

    def _alleviate(self) -> None:
        """pycma's changes of representation for an ill-conditioned C (``ask_geno``).

        They leave the search distribution as it is, up to rounding (and, as pycma's,
        the overall one resets C to C_0 from the last eigendecomposition): where the
        diagonal of C spans 1e8 or more, its square roots move into the coordinate
        scaling and C becomes the correlation matrix (``alleviate_conditioning_in_
        coordinates``); where the condition of C (by the last eigendecomposition)
        reaches 1e12, once per trial, sqrt(C) and the scaling move into the transform
        and C restarts at C_0 (``alleviate_conditioning``).
        """
        diagonal = np.diagonal(self.C, axis1=1, axis2=2)
        rows = np.flatnonzero(diagonal.max(axis=1) / diagonal.min(axis=1) >= 1e8)
        if rows.size:
            self._decompose(rows[self.stale[rows]])
            factors = np.sqrt(np.diagonal(self.C[rows], axis1=1, axis2=2))
            c = self.C[rows] / factors[:, :, None] / factors[:, None, :]
            self.C[rows] = (c + np.swapaxes(c, 1, 2)) / 2
            self.stale[rows] = True
            self._decompose(rows)
            self.scaling[rows] *= factors
            self.pc[rows] /= factors
        ratio = self.D.max(axis=1) / self.D.min(axis=1)
        rows = np.flatnonzero(~self.transformed & (ratio * ratio >= 1e12))
        for r in rows:
            root = scaled_gram(self.B[r], self.D[r])
            root_inverse = scaled_gram(self.B[r], 1 / self.D[r])
            self.pc[r] = matvec(root_inverse, self.pc[r])
            self.transform[r] = self.scaling[r][:, None] * root
            self.transform_inverse[r] = root_inverse / self.scaling[r][None, :]
            self.mean[r] = matvec(self.transform_inverse[r], self.mean[r])
            self.scaling[r] = 1.0
            self.C[r] = np.diag(self.p.c0_diagonal)
            self.B[r] = np.eye(self.p.n)
            self.D[r] = np.sqrt(self.p.c0_diagonal)
            self.stale[r] = False
            self.transformed[r] = True

    def _genotypes(self, z: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """m + sigma * s * (B (D z)) for the rows' normals z (R, k, n)."""
        y = self.scaling[rows][:, None, :] * matvec_batch(
            self.B[rows], self.D[rows][:, None, :] * z
        )
        return self.mean[rows][:, None, :] + self.sigma[rows][:, None, None] * y

    def _phenotypes(self, g: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The candidates ``A g`` of genotypes g (R, k, n); A = I (exactly g) until transformed."""
        moved = self.transformed[rows]
        if not moved.any():
            return g
        return np.where(moved[:, None, None], matvec_batch(self.transform[rows], g), g)

    def _inside(self, x: np.ndarray) -> np.ndarray:
        return np.all(np.abs(x) <= self.bound, axis=-1)

    def ask(self) -> np.ndarray:
        self._alleviate()
        self._decompose(np.flatnonzero(self.stale))
        lam, t = self.p.popsize, self.trials
        every = np.arange(t)
        g = self._genotypes(self.streams.peek(every, lam))
        x = self._phenotypes(g)
        self.streams.advance(every, lam)
        clipped = np.zeros((t, lam), dtype=bool)
        outside = ~self._inside(x)
        for i in range(lam):  # candidate order: slot i's redraws come before slot i + 1's
            rows = np.flatnonzero(outside[:, i])
            drawn = np.zeros(rows.size, dtype=np.int64)
            look = 16
            while rows.size and self.max_redraws:
                # peek at the next draws of each row; consume up to the first inside one
                allowed = self.max_redraws - drawn
                look = int(min(look, allowed.max()))
                genotypes = self._genotypes(self.streams.peek(rows, look), rows)
                tries = self._phenotypes(genotypes, rows)  # (R, look, n)
                ok = self._inside(tries) & (np.arange(look)[None, :] < allowed[:, None])
                hit = ok.any(axis=1)
                used = np.where(hit, ok.argmax(axis=1) + 1, np.minimum(allowed, look))
                self.streams.advance(rows, used)
                drawn += used
                pick = np.arange(rows.size), used - 1
                x[rows, i], g[rows, i] = tries[pick], genotypes[pick]
                done = hit | (drawn >= self.max_redraws)
                self.redraws[rows[done]] += drawn[done]
                rows, drawn = rows[~done], drawn[~done]
                look *= 2
            # still outside after max_redraws redraws: the last draw is clipped into the box
            failed = np.flatnonzero(outside[:, i] & ~self._inside(x[:, i]))
            x[failed, i] = np.clip(x[failed, i], -self.bound, self.bound)
            self.fallbacks[failed] += 1
            clipped[failed, i] = True
        self._asked = (x, g, clipped)
        return x.copy()

    def tell(self, fitness: np.ndarray) -> None:
        """Update every trial from the fitness (T, lambda) of the last ``ask``'s candidates."""
        assert self._asked is not None
        p = self.p
        fitness = np.asarray(fitness, dtype=np.float64)
        x, g, clipped = self._asked
        old_mean, sigma, s = self.mean, self.sigma, self.scaling
        self.iterations += 1
        if clipped.any():
            g = self._repair(x, g, clipped)
        order = np.argsort(fitness, axis=1, kind="stable")
        parents = np.take_along_axis(g, order[:, : p.mu, None], axis=1)  # (T, mu, n)
        self.mean = weighted_sum_batch(p.weights, parents)
        shift = self.mean - old_mean
        # p_sigma with C^(-1/2) of the distribution just sampled (B, D not yet renewed)
        rotated = matvec_t_batch(self.B, (shift / s)[:, None, :])[:, 0] / self.D  # B^T shift / D
        z_mean = matvec_batch(self.B, rotated[:, None, :])[:, 0] * (
            math.sqrt(p.mueff) / sigma[:, None]
        )
        self.ps = (1 - p.cs) * self.ps + math.sqrt(p.cs * (2 - p.cs)) * z_mean
        length2 = squared_norms(self.ps) / (1 - powi_array(1 - p.cs, 2 * self.iterations))
        hsig = (length2 / p.n - 1 < p.hsig_threshold).astype(np.float64)
        path_rate = hsig * math.sqrt(p.cc * (2 - p.cc) * p.mueff) / sigma
        self.pc = (1 - p.cc) * self.pc + path_rate[:, None] * shift / s
        c1a = p.c1 * (1 - (1 - hsig * hsig) * p.cc * (2 - p.cc))
        steps = (parents - old_mean[:, None, :]) / (sigma[:, None, None] * s[:, None, :])
        rank_mu = weighted_outer_sum_batch(p.cmu * p.weights, steps)
        decay = 1 - c1a - p.cmu * math.fsum(p.weights)
        self.C = (
            decay[:, None, None] * self.C
            + p.c1 * self.pc[:, :, None] * self.pc[:, None, :]
            + rank_mu
        )
        self.stale[:] = True
        log_step = (np.sqrt(squared_norms(self.ps)) / p.chi_n - 1) * (p.cs / p.damps)
        self.sigma = sigma * exp_array(np.clip(log_step, -p.max_log_step, p.max_log_step))
        sorted_fitness = np.sort(fitness, axis=1)
        flat = sorted_fitness[:, 0] == sorted_fitness[:, math.ceil(0.7 * p.popsize) - 1]
        self.flat_generations += flat
        if self.flat_sigma_increase:
            self.sigma = np.where(flat, self.sigma * p.flat_factor, self.sigma)
        self._asked = None

    def _repair(self, x: np.ndarray, g: np.ndarray, clipped: np.ndarray) -> np.ndarray:
        """Genotypes of clipped candidates, Mahalanobis length clipped at repair_length.

        pycma knows a clipped candidate by its phenotype only: it maps it back (A^-1 x)
        and repairs it as a solution it did not sample (``repair_genotype``).
        """
        g = g.copy()
        for r, i in zip(*np.nonzero(clipped), strict=True):
            back = matvec(self.transform_inverse[r], x[r, i]) if self.transformed[r] else x[r, i]
            dx = back - self.mean[r]
            rotated = matvec_t(self.B[r], dx / self.scaling[r]) / self.D[r]
            fac = (
                math.sqrt(squared_norms(rotated[None, :])[0]) / self.sigma[r] / self.p.repair_length
            )
            g[r, i] = dx / fac + self.mean[r] if fac > 1 else back
        return g

    def keep(self, rows: np.ndarray) -> None:
        """Drop every trial not in ``rows`` (their state is not needed any more)."""
        for name in self.STATE:
            setattr(self, name, getattr(self, name)[rows])
        if self._asked is not None:  # between ask and tell
            self._asked = tuple(a[rows] for a in self._asked)  # type: ignore[assignment]
        self.streams.keep(rows)


# ----------------------------------------------------------------------------- trial protocol


@dataclass(frozen=True)
class LockstepTrial:
    """One finished trial of ``run_lockstep``."""

    solved: bool
    evaluations: int  # up to and including the solving candidate, or the budget
    generations: int
    x_best: np.ndarray  # the solution, or the best candidate seen (first on ties)
    f_best: float
    improvements: tuple[tuple[int, float], ...]  # (evaluation, fitness) where the best fell
    redraws: int
    fallbacks: int
    flat_generations: int
    wall_s: float  # from the batch's start to this trial's end


def run_lockstep(
    optimizer: BatchCMAES,
    evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    budget: int,
) -> list[LockstepTrial]:
    """Every trial of ``optimizer`` until solved or out of budget; results in trial order.

    ``evaluate(candidates)`` scores (k, n) candidates, one evaluation each, returning
    fitness (k,) to minimise and solved (k,) flags.
    """
    if budget < 1:
        raise ValueError("budget must be at least 1")
    started = time.perf_counter()
    total = optimizer.trials
    lam = optimizer.popsize
    ids = np.arange(total)  # the trial of each optimizer row
    evaluations = np.zeros(total, dtype=np.int64)
    generations = np.zeros(total, dtype=np.int64)
    f_best = np.full(total, np.inf)
    x_best: list[np.ndarray | None] = [None] * total
    improvements: list[list[tuple[int, float]]] = [[] for _ in range(total)]
    out: list[LockstepTrial | None] = [None] * total
    slots = np.arange(lam)
    while ids.size:
        x = optimizer.ask()
        remaining = budget - evaluations[ids]
        count = np.minimum(lam, remaining)
        scored = slots[None, :] < count[:, None]  # the last generation is cut to the budget
        fitness = np.full((ids.size, lam), np.inf)
        solved = np.zeros((ids.size, lam), dtype=bool)
        f, s = evaluate(x[scored])
        fitness[scored] = f
        solved[scored] = s
        hit = solved.any(axis=1)
        used = np.where(hit, solved.argmax(axis=1) + 1, count)
        counted = np.where(slots[None, :] < used[:, None], fitness, np.inf)
        before = np.minimum.accumulate(
            np.concatenate([f_best[ids][:, None], counted[:, :-1]], axis=1), axis=1
        )
        for r, i in zip(*np.nonzero(counted < before), strict=True):  # strict: first of ties
            trial = ids[r]
            improvements[trial].append((int(evaluations[trial] + i + 1), float(counted[r, i])))
            x_best[trial] = x[r, i].copy()
        f_best[ids] = np.minimum(f_best[ids], counted.min(axis=1))
        for r in np.flatnonzero(hit):  # a solution is the result, whatever its fitness
            first = used[r] - 1
            x_best[ids[r]], f_best[ids[r]] = x[r, first].copy(), fitness[r, first]
        evaluations[ids] += used
        generations[ids] += 1
        done = hit | (count < lam) | (evaluations[ids] >= budget)
        for r in np.flatnonzero(done):
            trial = ids[r]
            best = x_best[trial]
            assert best is not None
            out[trial] = LockstepTrial(
                solved=bool(hit[r]),
                evaluations=int(evaluations[trial]),
                generations=int(generations[trial]),
                x_best=best,
                f_best=float(f_best[trial]),
                improvements=tuple(improvements[trial]),
                redraws=int(optimizer.redraws[r]),
                fallbacks=int(optimizer.fallbacks[r]),
                flat_generations=int(optimizer.flat_generations[r]),
                wall_s=time.perf_counter() - started,
            )
        if done.all():
            break
        going = np.flatnonzero(~done)
        if going.size < ids.size:
            optimizer.keep(going)
            fitness = fitness[going]
            ids = ids[going]
        optimizer.tell(fitness)
    return [t for t in out if t is not None]

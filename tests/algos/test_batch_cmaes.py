"""The batched CMA-ES: pycma's constants, a plain transcription step for step, pycma itself.

Three checks that ``BatchCMAES`` is pycma's CMA-ES with ``CMA_active=False``:

- its constants, read from pycma at run time, equal the textbook formulas (Hansen's
  tutorial, as pycma 4 computes them);
- step for step, from the same standard-normal draws, it equals ``Transcription``
  below, one trial of the update equations written out plainly (to 1e-12);
- it follows pycma itself (``BoxedCMAES(active=False)``, same generator) candidate for
  candidate, redraws and fallbacks included, until rounding differences grow.

The batch decomposes C with ``orlcli.algos.linalg.eigh`` (Jacobi), whose eigenvectors
may have the other sign than LAPACK's: the two references decompose with it too, so
that the same draws give the same candidates. That the decomposition is C's is
tests/algos/test_linalg.py's business.

The double-pole distributions against pycma are in tests/experiments.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special

from orlcli.algos.batch_cmaes import (
    BatchCMAES,
    NormalStreams,
    pycma_parameters,
    run_lockstep,
)
from orlcli.algos.cmaes import CMAES, BoxedCMAES
from orlcli.algos.linalg import eigh
from orlcli.algos.search import Evaluation, run_search


def generators(seeds) -> list[np.random.Generator]:
    """The generators ``CMAES`` builds from these seeds (so both draw the same normals)."""
    return [np.random.Generator(np.random.PCG64(np.random.SeedSequence(s))) for s in seeds]


def sphere(x: np.ndarray, center: float = 0.0) -> np.ndarray:
    return ((x - center) ** 2).sum(axis=-1)


def ellipsoid(x: np.ndarray) -> np.ndarray:
    n = x.shape[-1]
    return (1e6 ** (np.arange(n) / (n - 1)) * x**2).sum(axis=-1)


# ----------------------------------------------------------------------------- constants


@pytest.mark.parametrize(("n", "lam"), [(6, 6), (10, 10), (3, 7)])
def test_constants_read_from_pycma_are_the_textbook_formulas(n: int, lam: int) -> None:
    p = pycma_parameters(n, lam)
    mu = lam // 2
    w = math.log((lam + 1) / 2) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    mueff = 1 / (w**2).sum()
    assert p.mu == mu
    np.testing.assert_allclose(p.weights, w, rtol=1e-14)
    assert p.mueff == pytest.approx(mueff, rel=1e-14)
    assert p.cc == pytest.approx((4 + mueff / n) / (n + 4 + 2 * mueff / n), rel=1e-14)
    c1 = 2 / ((n + 1.3) ** 2 + mueff)  # pycma scales it by min(1, lambda / 6): 1 here
    assert p.c1 == pytest.approx(c1, rel=1e-14)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff + 0.25) / ((n + 2) ** 2 + mueff))
    assert p.cmu == pytest.approx(cmu, rel=1e-14)
    cs = min(0.5, (mueff + 2) / (n + mueff + 3))  # pycma caps c_sigma at 1/2
    assert p.cs == pytest.approx(cs, rel=1e-14)
    # d_sigma = 1 + 2 max(0, sqrt((mu_eff - 1) / (n + 1)) - 1) + c_s: the max is 0 here
    assert math.sqrt((mueff - 1) / (n + 1)) < 1
    assert p.damps == pytest.approx(1 + cs, rel=1e-14)
    exact_chi = math.sqrt(2) * special.gamma((n + 1) / 2) / special.gamma(n / 2)
    assert exact_chi <= p.chi_n < exact_chi * (1 + 5e-5)  # pycma's approximation of E||N||
    np.testing.assert_allclose(p.c0_diagonal, np.exp(1e-4 / n * np.arange(n)), rtol=1e-15)
    assert p.max_log_step == 1.0
    assert p.hsig_threshold == 1 + 4 / (n + 1)
    assert p.repair_length == math.sqrt(n) + 2 * n / (n + 2)


def test_a_fresh_batch_starts_where_pycma_starts() -> None:
    es = CMAES(np.zeros(6), 1.0, seed=0, popsize=6, options={"CMA_active": False}).es
    batch = BatchCMAES(np.zeros(6), 1.0, generators([0, 1]), bound=50, max_redraws=9, popsize=6)
    for t in range(2):
        np.testing.assert_array_equal(batch.C[t], es.sm.C)
        np.testing.assert_array_equal(batch.B[t], es.sm.B)
        np.testing.assert_array_equal(batch.D[t], es.sm.D)


def test_normal_streams_read_each_generator_in_draw_order() -> None:
    streams = NormalStreams(generators([4, 5]), 3)
    rows = np.array([0, 1])
    got = [[], []]
    for count in (6, 1, 300, 2, 7):  # 300 is more than one block
        block = streams.peek(rows, count)
        used = np.array([count, max(1, count // 2)])
        streams.advance(rows, used)
        for r in (0, 1):
            got[r].extend(block[r, : used[r]])
    for r, g in enumerate(generators([4, 5])):
        np.testing.assert_array_equal(np.array(got[r]), g.standard_normal((len(got[r]), 3)))


# ----------------------------------------------------------------------------- transcription


class Transcription:
    """One trial of pycma's CMA-ES with CMA_active=False, written out plainly.

    The update equations of Hansen's tutorial in pycma's variant (h_sigma with its
    bias correction, CSA with E||N(0, I)|| and the log-step clipped to [-1, 1]), the
    box redraws of ``BoxedCMAES``, pycma's repair of a clipped candidate, and pycma's
    changes of representation of an ill-conditioned C (``alleviate_conditioning`` and
    ``alleviate_conditioning_in_coordinates``): a candidate is ``A g`` for a genotype
    ``g = m + sigma * s * (B D z)``. It draws one normal vector at a time from ``rng``
    and decomposes C with the batch's eigensolver (its eigenvectors' signs decide which
    candidates the draws give), everything else with numpy.
    """

    def __init__(self, x0, sigma0, rng, bound, max_redraws, lam, c, flat_escape=False):
        p = pycma_parameters(len(x0), lam)
        self.p, self.rng, self.bound, self.max_redraws = p, rng, bound, max_redraws
        self.m = np.array(x0, dtype=float)
        self.sigma = float(sigma0)
        self.C = np.array(c, dtype=float)
        self.stale = True
        self.decompose()
        self.pc = np.zeros(p.n)
        self.ps = np.zeros(p.n)
        self.s = np.ones(p.n)
        self.A = self.A_inv = np.eye(p.n)
        self.transformed = False
        self.g = 0
        self.flat_escape = flat_escape
        self.redraws = self.fallbacks = self.flat_generations = 0

    def decompose(self) -> None:
        if self.stale:
            self.C = (self.C + self.C.T) / 2
            values, self.B = eigh(self.C)
            self.D = np.sqrt(values)
            self.stale = False

    def alleviate(self) -> None:
        diagonal = np.diag(self.C)
        if diagonal.max() / diagonal.min() >= 1e8:  # C -> correlation matrix, s takes the rest
            self.decompose()
            f = np.sqrt(np.diag(self.C))
            self.C = self.C / np.outer(f, f)
            self.stale = True
            self.decompose()
            self.s = self.s * f
            self.pc = self.pc / f
        if not self.transformed and (self.D.max() / self.D.min()) ** 2 >= 1e12:
            root = self.B @ np.diag(self.D) @ self.B.T  # from the last decomposition
            root_inv = self.B @ np.diag(1 / self.D) @ self.B.T
            self.pc = root_inv @ self.pc
            self.A, self.A_inv = np.diag(self.s) @ root, root_inv @ np.diag(1 / self.s)
            self.m = self.A_inv @ self.m
            self.s = np.ones(self.p.n)
            self.C = np.diag(self.p.c0_diagonal)
            self.B, self.D = np.eye(self.p.n), np.sqrt(self.p.c0_diagonal)
            self.transformed = True

    def draw(self) -> tuple[np.ndarray, np.ndarray]:
        z = self.rng.standard_normal(self.p.n)
        g = self.m + self.sigma * self.s * (self.B @ (self.D * z))
        return self.A @ g, g

    def inside(self, x) -> bool:
        return bool(np.all(np.abs(x) <= self.bound))

    def ask(self) -> np.ndarray:
        self.alleviate()
        self.decompose()
        drawn = [self.draw() for _ in range(self.p.popsize)]
        self.x, self.genotypes = [d[0] for d in drawn], [d[1] for d in drawn]
        self.clipped = [False] * self.p.popsize
        for i in range(self.p.popsize):
            redraws = 0
            while not self.inside(self.x[i]):
                if redraws == self.max_redraws:
                    self.x[i] = np.clip(self.x[i], -self.bound, self.bound)
                    self.clipped[i] = True
                    self.fallbacks += 1
                    break
                self.x[i], self.genotypes[i] = self.draw()
                redraws += 1
            self.redraws += redraws
        return np.array(self.x)

    def tell(self, f: np.ndarray) -> None:
        p = self.p
        self.g += 1

        def inv_sqrt_c(v):  # C^(-1/2) v of the distribution just sampled, as pycma applies it
            return self.B @ ((self.B.T @ v) / self.D)

        genotypes = []
        for x, g, clipped in zip(self.x, self.genotypes, self.clipped, strict=True):
            if clipped:  # known by its phenotype only: mapped back, then repaired
                g = self.A_inv @ x
                length = np.linalg.norm(inv_sqrt_c((g - self.m) / self.s)) / self.sigma
                if length > p.repair_length:
                    g = self.m + (g - self.m) * p.repair_length / length
            genotypes.append(g)
        order = np.argsort(f, kind="stable")
        parents = [genotypes[order[k]] for k in range(p.mu)]
        new_mean = sum(p.weights[k] * parents[k] for k in range(p.mu))
        u = [(g - self.m) / (self.sigma * self.s) for g in parents]  # scaled steps
        u_w = (new_mean - self.m) / (self.sigma * self.s)
        self.m = new_mean
        self.ps = (1 - p.cs) * self.ps + math.sqrt(p.cs * (2 - p.cs) * p.mueff) * inv_sqrt_c(u_w)
        norm2 = self.ps @ self.ps / (1 - (1 - p.cs) ** (2 * self.g))
        hsig = 1.0 if norm2 / p.n - 1 < 1 + 4 / (p.n + 1) else 0.0
        self.pc = (1 - p.cc) * self.pc + hsig * math.sqrt(p.cc * (2 - p.cc) * p.mueff) * u_w
        rank_mu = sum(p.weights[k] * np.outer(u[k], u[k]) for k in range(p.mu))
        self.C = (
            (1 - p.c1 - p.cmu + (1 - hsig) * p.c1 * p.cc * (2 - p.cc)) * self.C
            + p.c1 * np.outer(self.pc, self.pc)
            + p.cmu * rank_mu
        )
        self.stale = True
        step = (np.linalg.norm(self.ps) / p.chi_n - 1) * p.cs / p.damps
        self.sigma *= math.exp(min(1.0, max(-1.0, step)))
        ranked = np.sort(f)
        if ranked[0] == ranked[math.ceil(0.7 * p.popsize) - 1]:
            self.flat_generations += 1
            if self.flat_escape:
                self.sigma *= math.exp(0.2 + p.cs / p.damps)


def random_covariance(rng: np.random.Generator, n: int) -> np.ndarray:
    """An SPD matrix with well separated eigenvalues (from 0.5 to 2)."""
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return q @ np.diag(np.linspace(0.5, 2.0, n) ** 2) @ q.T


ROTATION, _ = np.linalg.qr(np.random.default_rng(0).standard_normal((6, 6)))


def rotated_ellipsoid(x: np.ndarray) -> np.ndarray:
    """Condition 1e14 in rotated axes: C's condition reaches 1e12, its diagonal does not."""
    return (1e14 ** (np.arange(6) / 5) * (x @ ROTATION.T) ** 2).sum(axis=-1)


def steep_ellipsoid(x: np.ndarray) -> np.ndarray:
    """Condition 1e12 along the axes: C's diagonal comes to span 1e8."""
    return (1e12 ** (np.arange(6) / 5) * x**2).sum(axis=-1)


SCENARIOS = {
    # name: (x0, sigma0, bound, max_redraws, fitness, flat_escape, generations)
    "sphere": (np.full(6, 3.0), 1.0, 1e9, 10, sphere, False, 150),
    "ellipsoid": (np.full(6, 1.0), 0.5, 1e9, 10, ellipsoid, False, 250),
    # optimum at the box's edge: many redraws, and clipped fallbacks (max_redraws = 2)
    "box": (np.full(6, 4.5), 1.0, 5.0, 2, lambda x: sphere(x, 4.9), False, 120),
    # a staircase: ties, flat generations and purecmaes.m's sigma increase
    "flat": (np.zeros(6), 0.05, 1e9, 10, lambda x: np.floor(sphere(x, 1.0)), True, 80),
    # C's diagonal spans 1e8: the coordinate scaling takes it over
    "scaling": (np.full(6, 1.0), 1.0, 1e9, 10, steep_ellipsoid, False, 600),
    # C's condition reaches 1e12: the transform takes sqrt(C) over, with a box around
    "transform": (np.full(6, 1.0), 1.0, 2.5, 2, rotated_ellipsoid, False, 950),
}


def close(got, expected, scale: float = 0.0, floor: float = 0.0) -> bool:
    """Equal to 1e-12 relative to the larger of ``expected``'s magnitude and ``scale``,
    plus an absolute ``floor``."""
    error = np.abs(np.asarray(got) - expected).max()
    return bool(error <= 1e-12 * max(np.abs(expected).max(), scale) + floor)


def resolution(batch: BatchCMAES, t: int) -> float:
    """The rounding of trial t's mean in units of sigma along its narrowest axis.

    p_sigma is C^(-1/2) times the mean shift over sigma: a last-bit difference in the
    mean, eps |m|, reaches it divided by the narrowest axis, sigma * min(s) * min(D).
    Where C is ill-conditioned this floor exceeds 1e-12 for any two implementations;
    it is doubled, as each of the two rounds its mean its own way.
    """
    narrowest = batch.sigma[t] * batch.scaling[t].min() * batch.D[t].min()
    return float(2 * np.finfo(float).eps * np.abs(batch.mean[t]).max() / narrowest)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_step_for_step_equal_to_the_transcription(name: str) -> None:
    """Every generation: the same candidates from the same draws, then the same update.

    Each generation starts both from the batch's state (mean, sigma, C, paths), so the
    check is of one step at a time; rounding differences do not pile up. The start is a
    covariance with separated eigenvalues: pycma's C_0 is isotropic up to 1e-4, and
    near-equal eigenvalues leave the eigenvectors, and so the samples, to the last bit of C.
    """
    x0, sigma0, bound, max_redraws, fitness, flat_escape, generations = SCENARIOS[name]
    seeds = [11, 12, 13]
    c0 = [random_covariance(np.random.default_rng(s), 6) for s in seeds]
    batch = BatchCMAES(
        x0, sigma0, generators(seeds), bound, max_redraws, popsize=6,
        flat_sigma_increase=flat_escape,
    )  # fmt: skip
    for t, c in enumerate(c0):  # the public state: C and its eigendecomposition
        values, vectors = eigh(c)
        batch.C[t], batch.B[t], batch.D[t] = c, vectors, np.sqrt(values)
    plain = [
        Transcription(x0, sigma0, g, bound, max_redraws, 6, c, flat_escape)
        for g, c in zip(generators(seeds), c0, strict=True)
    ]
    for _ in range(generations):
        was_transformed = batch.transformed.copy()
        x = batch.ask()
        for t, ref in enumerate(plain):
            # x = A g: rounding in g reaches x amplified by A's condition (1 until transformed)
            floor = np.finfo(float).eps * np.abs(x[t]).max() * np.linalg.cond(batch.transform[t])
            assert close(x[t], ref.ask(), ref.sigma * ref.D.max(), floor)
        f = fitness(x)
        floors = [resolution(batch, t) for t in range(len(plain))]
        batch.tell(f)
        for t, ref in enumerate(plain):
            ref.tell(f[t])
            scale = ref.sigma * ref.D.max()
            # m and pc were mapped through A^-1 when the transform was set
            mapped = np.finfo(float).eps * np.linalg.cond(batch.transform[t])
            assert close(batch.mean[t], ref.m, scale, mapped * np.abs(ref.m).max())
            assert close(batch.sigma[t], ref.sigma, floor=ref.sigma * floors[t])
            # ... and in that generation pc's mapping error enters C's rank-one term
            rank_one = 2 * ref.p.c1 * mapped * np.abs(ref.pc).max() ** 2
            assert close(batch.C[t], ref.C, floor=rank_one * (not was_transformed[t]))
            assert close(batch.pc[t], ref.pc, scale, mapped * np.abs(ref.pc).max())
            assert close(batch.ps[t], ref.ps, 1.0, floor=floors[t])
            assert close(batch.scaling[t], ref.s) and close(batch.transform[t], ref.A)
            ref.m, ref.sigma, ref.C = batch.mean[t].copy(), batch.sigma[t], batch.C[t].copy()
            ref.pc, ref.ps = batch.pc[t].copy(), batch.ps[t].copy()
    for t, ref in enumerate(plain):
        assert batch.redraws[t] == ref.redraws
        assert batch.fallbacks[t] == ref.fallbacks
        assert batch.flat_generations[t] == ref.flat_generations
    if name == "box":
        assert batch.redraws.min() > 0 and batch.fallbacks.min() > 0
    if name == "flat":
        assert batch.flat_generations.min() > 0
    if name == "scaling":
        assert np.all((batch.scaling != 1).any(axis=1))
    if name == "transform":
        assert batch.transformed.any() and batch.fallbacks.min() > 0


# ----------------------------------------------------------------------------- pycma itself


@pytest.mark.parametrize(
    ("x0", "sigma0", "bound", "fitness"),
    [
        (np.full(6, 1.0), 1.0, 1e9, sphere),
        (np.full(6, 1.0), 1.0, 1e9, ellipsoid),
        (np.full(6, 4.5), 1.0, 5.0, lambda x: sphere(x, 4.9)),  # redraws and fallbacks
        (np.zeros(6), 50.0, 50.0, sphere),  # the double pole's box at sigma0 = 50
    ],
)
def test_candidate_for_candidate_equal_to_pycma_without_active_update(
    x0, sigma0, bound, fitness
) -> None:
    """Same generator, same draws: pycma's candidates, until rounding differences grow.

    pycma decomposes C with the batch's eigensolver (its option ``CMA_eigenmethod``),
    so that both turn the same draws into the same candidates.
    """
    seeds = [0, 1, 2, 3]
    batch = BatchCMAES(x0, sigma0, generators(seeds), bound, max_redraws=3, popsize=6)
    options = {"CMA_eigenmethod": eigh}
    ref = [
        BoxedCMAES(
            x0, sigma0, s, bound=bound, max_redraws=3, popsize=6, active=False, options=options
        )
        for s in seeds
    ]
    for generation in range(40):
        x = batch.ask()
        expected = np.stack([r.ask() for r in ref])
        scale = (batch.sigma * batch.D.max(axis=1))[:, None, None]
        assert np.all(np.abs(x - expected) <= 1e-7 * scale), generation
        f = fitness(x)
        batch.tell(f)
        for r, xs, fs in zip(ref, expected, f, strict=True):
            r.tell(xs, fs)
        np.testing.assert_allclose(batch.sigma, [r.es.sigma for r in ref], rtol=1e-7)
    assert list(batch.redraws) == [r.redraws for r in ref]
    assert list(batch.fallbacks) == [r.fallbacks for r in ref]


# ----------------------------------------------------------------------------- the trial protocol


class OneTrial:
    """One trial of a ``BatchCMAES`` as an ask/tell ``Optimizer`` of ``run_search``."""

    name = "batch"

    def __init__(self, batch: BatchCMAES) -> None:
        self.batch = batch

    @property
    def step_size(self) -> float:
        return float(self.batch.sigma[0])

    def ask(self) -> np.ndarray:
        return self.batch.ask()[0]

    def tell(self, candidates, fitness, records=()) -> None:
        self.batch.tell(np.asarray(fitness)[None, :])

    def stop(self) -> dict:
        return {}


class Threshold:
    """Sphere fitness; a candidate below ``target`` solves the task."""

    def __init__(self, target: float) -> None:
        self.target = target

    def evaluate(self, candidates: np.ndarray) -> Evaluation:
        f = sphere(candidates)
        return Evaluation(f, f < self.target, list(f))

    def __call__(self, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f = sphere(candidates)
        return f, f < self.target


@pytest.mark.parametrize(("target", "budget"), [(1e-3, 100_000), (1e-30, 301), (1e-30, 300)])
def test_run_lockstep_is_run_search_for_every_trial(target: float, budget: int) -> None:
    """Solved at the first solving candidate, or cut to the budget, as ``run_search``."""
    seeds = [5, 6, 7, 8]
    args = (np.full(6, 2.0), 0.5)
    together = run_lockstep(
        BatchCMAES(*args, generators(seeds), 1e9, 10, popsize=6), Threshold(target), budget
    )
    for seed, trial in zip(seeds, together, strict=True):
        alone = BatchCMAES(*args, generators([seed]), 1e9, 10, popsize=6)
        search = run_search(OneTrial(alone), Threshold(target), budget)
        assert trial.solved == search.solved
        assert trial.evaluations == search.evaluations
        assert trial.generations == search.generations
        np.testing.assert_array_equal(trial.x_best, search.x_best)
        assert trial.f_best == search.f_best
        improvements, best = [], math.inf
        for e, f in enumerate(search.records, start=1):
            if f < best:
                improvements.append((e, f))
                best = f
        assert list(trial.improvements) == improvements
    assert all(t.solved for t in together) == (target == 1e-3)
    if target < 1e-3:
        assert all(t.evaluations == budget for t in together)


def test_a_trial_does_not_depend_on_its_batch() -> None:
    """Bit for bit: no operation mixes trials, so a trial's search is its seed's alone."""
    seeds = list(range(20, 27))
    args = (np.zeros(6), 20.0)

    def run(seeds):
        return run_lockstep(
            BatchCMAES(*args, generators(seeds), 50.0, 5, popsize=6), Threshold(1e-6), 3000
        )

    together = run(seeds)
    for seed, trial in zip(seeds, together, strict=True):
        (alone,) = run([seed])
        assert alone.improvements == trial.improvements
        np.testing.assert_array_equal(alone.x_best, trial.x_best)
        assert (alone.evaluations, alone.redraws, alone.fallbacks) == (
            trial.evaluations, trial.redraws, trial.fallbacks,
        )  # fmt: skip


# ----------------------------------------------------------------------------- performance


def evaluations_to_target(fitness, batch: bool, seeds, target: float = 1e-8) -> list[int]:
    """Evaluations until a candidate's fitness is below ``target``, per seed."""
    x0, sigma0 = np.full(6, 1.0), 1.0

    def scored(x):
        f = fitness(x)
        return f, f < target

    if batch:
        trials = run_lockstep(
            BatchCMAES(x0, sigma0, generators(seeds), 1e9, 10, popsize=6), scored, 100_000
        )
        assert all(t.solved for t in trials)
        return [t.evaluations for t in trials]
    out = []
    for seed in seeds:
        es = CMAES(x0, sigma0, seed, popsize=6, options={"CMA_active": False})
        evaluations = 0
        while True:
            x = es.ask()
            f = fitness(x)
            hits = np.flatnonzero(f < target)
            if hits.size:
                out.append(evaluations + int(hits[0]) + 1)
                break
            evaluations += len(x)
            es.tell(x, f)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("fitness", [sphere, ellipsoid])
def test_median_evaluations_to_1e_8_within_10_percent_of_pycma(fitness) -> None:
    """51 runs each, n = 6, lambda = 6, from x0 = 1 with sigma0 = 1; pycma without active update.

    The runs use different seeds for the two (the same seeds would make them the same runs).
    """
    ours = np.median(evaluations_to_target(fitness, True, range(1000, 1051)))
    theirs = np.median(evaluations_to_target(fitness, False, range(2000, 2051)))
    assert abs(ours / theirs - 1) <= 0.10, (ours, theirs)

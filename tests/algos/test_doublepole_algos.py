"""The double-pole optimizers: boxed CMA-ES, random weight guessing and the episodic NAC."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from orlcli.algos import enac_kernel
from orlcli.algos.cmaes import BoxedCMAES
from orlcli.algos.enac import EpisodicNAC, natural_gradient
from orlcli.algos.enac_kernel import run_enac_trial
from orlcli.algos.random_search import RandomSearch
from orlcli.algos.search import Evaluation, run_search

BOUND = 50.0


class RecordingEvaluator:
    """Fitness = squared distance to ``target``; keeps every candidate it was asked to score."""

    def __init__(self, target: np.ndarray, solved_within: float = -1.0) -> None:
        self.target = np.asarray(target, dtype=np.float64)
        self.solved_within = solved_within
        self.seen: list[np.ndarray] = []
        self.firsts: list[int] = []

    def evaluate(self, candidates: np.ndarray) -> Evaluation:
        self.firsts.append(sum(len(c) for c in self.seen))
        self.seen.append(np.array(candidates, copy=True))
        distance = np.sum((candidates - self.target) ** 2, axis=1)
        return Evaluation(
            fitness=distance,
            solved=distance <= self.solved_within,
            records=[float(d) for d in distance],
        )


def record_draws(opt: BoxedCMAES) -> list[np.ndarray]:
    """Wrap pycma's ask so the test sees every raw draw (population draws and redraws)."""
    draws: list[np.ndarray] = []
    original = opt.es.ask

    def ask(*args, **kwargs):
        out = original(*args, **kwargs)
        draws.append(np.array(out, dtype=np.float64))
        return out

    opt.es.ask = ask
    return draws


# ----------------------------------------------------------------------------- BoxedCMAES


def test_boxed_cmaes_never_returns_a_candidate_outside_the_box_and_counts_redraws() -> None:
    opt = BoxedCMAES(np.zeros(6), 50.0, seed=3, bound=BOUND, max_redraws=1000, popsize=6)
    draws = record_draws(opt)
    rng = np.random.default_rng(0)
    for _ in range(20):
        population = opt.ask()
        assert population.shape == (6, 6)
        assert np.all(np.abs(population) <= BOUND)
        opt.tell(population, rng.standard_normal(6))
    # sigma0 = 50 puts about 1 - 0.68^6 ~ 90% of the first draws outside the box
    assert opt.redraws > 20
    assert opt.fallbacks == 0
    # every redraw is one ask(1) call beyond the 20 population draws
    singles = [d for d in draws if d.shape[0] == 1]
    assert len(draws) == 20 + opt.redraws and len(singles) == opt.redraws
    outside = sum(int(np.any(np.abs(d) > BOUND, axis=1).sum()) for d in draws)
    assert outside == opt.redraws  # each outside draw was discarded exactly once


def test_fallback_clips_the_last_draw_into_the_box() -> None:
    # the mean sits far outside the box in coordinate 0 only: every draw is outside
    x0 = np.array([200.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    opt = BoxedCMAES(x0, 1.0, seed=5, bound=BOUND, max_redraws=5, popsize=6)
    draws = record_draws(opt)
    population = opt.ask()
    assert opt.fallbacks == 6 and opt.redraws == 6 * 5
    assert np.all(np.abs(population) <= BOUND)
    # draws: one population of 6, then 5 single redraws per candidate
    assert len(draws) == 1 + 6 * 5
    for i in range(6):
        last = draws[1 + 5 * i + 4][0]  # the candidate's 5th (last) redraw
        assert last[0] > BOUND
        np.testing.assert_array_equal(population[i], np.clip(last, -BOUND, BOUND))
        assert population[i][0] == BOUND
        np.testing.assert_array_equal(population[i][1:], last[1:])  # inside coordinates kept


def test_fallback_far_outside_everywhere_and_max_redraws_zero() -> None:
    opt = BoxedCMAES(200.0 * np.ones(6), 1.0, seed=1, bound=BOUND, max_redraws=5, popsize=6)
    for generation in range(1, 4):
        population = opt.ask()
        np.testing.assert_array_equal(population, np.full((6, 6), BOUND))
        assert opt.fallbacks == 6 * generation and opt.redraws == 30 * generation
        opt.tell(population, np.arange(6.0))
    zero = BoxedCMAES(200.0 * np.ones(6), 1.0, seed=1, bound=BOUND, max_redraws=0, popsize=6)
    np.testing.assert_array_equal(zero.ask(), np.full((6, 6), BOUND))
    assert zero.redraws == 0 and zero.fallbacks == 6


@pytest.mark.parametrize(
    ("x0", "sigma0", "max_redraws"),
    [(0.0, 50.0, 1000), (0.0, 50.0, 2), (200.0, 50.0, 5), (200.0, 1.0, 5)],
)
def test_run_search_never_evaluates_an_outside_candidate(
    x0: float, sigma0: float, max_redraws: int
) -> None:
    # the optimum lies outside the box, so the distribution presses against its wall
    target = np.array([80.0, -70.0, 60.0, 0.0, 10.0, -90.0])
    opt = BoxedCMAES(
        np.full(6, x0), sigma0, seed=7, bound=BOUND, max_redraws=max_redraws, popsize=6,
        honour_stop=False,
    )  # fmt: skip
    evaluator = RecordingEvaluator(target)
    result = run_search(opt, evaluator, budget=301)
    seen = np.vstack(evaluator.seen)
    assert np.all(np.abs(seen) <= BOUND)
    # evaluations count evaluated candidates only, never the discarded draws
    assert result.evaluations == 301 == len(seen) == len(result.records)
    assert evaluator.firsts == list(range(0, 301, 6))
    assert len(evaluator.seen[-1]) == 1  # the last generation was cut to the budget
    assert opt.redraws > 0
    assert result.stop_reason == "budget"
    assert np.all(np.abs(result.x_best) <= BOUND)
    if max_redraws < 1000:
        assert opt.fallbacks > 0
        # a clipped fallback has a coordinate exactly on the wall (a draw almost never has)
        assert np.any(np.abs(seen) == BOUND)
    if x0 == 200.0 and sigma0 == 1.0:
        # the mean starts 150 sigma outside: the first generation is all fallbacks
        np.testing.assert_array_equal(evaluator.seen[0], np.full((6, 6), BOUND))
    if x0 == 0.0:
        # the search still works in the box: it gets near the box's corner closest to the target
        corner = float(np.sum((np.clip(target, -BOUND, BOUND) - target) ** 2))
        assert result.f_best < corner + 500


def test_honour_stop_false_ignores_pycma_termination() -> None:
    for honour, expect_stop in ((True, True), (False, False)):
        opt = BoxedCMAES(
            np.zeros(6), 1.0, seed=2, bound=BOUND, max_redraws=10, popsize=6,
            honour_stop=honour, options={"maxiter": 1},
        )  # fmt: skip
        population = opt.ask()
        opt.tell(population, np.arange(6.0))
        assert bool(opt.es.stop()) is True  # pycma itself wants to stop
        assert bool(opt.stop()) is expect_stop
        if not honour:
            assert opt.stop() == {}


def test_boxed_cmaes_same_seed_same_candidates() -> None:
    def run(seed: int) -> np.ndarray:
        opt = BoxedCMAES(np.zeros(6), 20.0, seed=seed, bound=BOUND, max_redraws=100, popsize=6)
        out = []
        for _ in range(5):
            p = opt.ask()
            out.append(p)
            opt.tell(p, np.sum(p**2, axis=1))
        return np.vstack(out)

    np.testing.assert_array_equal(run(11), run(11))
    assert not np.array_equal(run(11), run(12))


# ----------------------------------------------------------------------------- RandomSearch


@pytest.mark.slow
def test_random_search_draws_inside_the_box_and_is_seeded() -> None:
    for theta_max in (0.001, 5.0, 50.0):
        opt = RandomSearch(6, theta_max, np.random.default_rng(4), batch=100)
        draws = np.vstack([opt.ask() for _ in range(20)])
        assert draws.shape == (2000, 6)
        assert np.all(np.abs(draws) <= theta_max)
        # uniform: the box is filled (each coordinate reaches close to both walls)
        assert np.all(draws.max(axis=0) > 0.99 * theta_max)
        assert np.all(draws.min(axis=0) < -0.99 * theta_max)
        assert abs(draws.mean()) < 0.05 * theta_max
        assert opt.step_size == theta_max and opt.stop() == {}
    a = RandomSearch(6, 5.0, np.random.default_rng(9)).ask()
    b = RandomSearch(6, 5.0, np.random.default_rng(9)).ask()
    c = RandomSearch(6, 5.0, np.random.default_rng(10)).ask()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    with pytest.raises(ValueError):
        RandomSearch(6, 0.0, np.random.default_rng(0))


def test_uniform_draws_in_a_batch_equal_draws_one_at_a_time() -> None:
    # The premise of "batching does not change the search": numpy's Generator.uniform
    # fills (100, 6) in the same order as 100 separate (1, 6) calls.
    batch = np.random.default_rng(123).uniform(-5, 5, size=(100, 6))
    rng = np.random.default_rng(123)
    single = np.vstack([rng.uniform(-5, 5, size=(1, 6)) for _ in range(100)])
    np.testing.assert_array_equal(batch, single)


@pytest.mark.parametrize(("budget", "threshold"), [(10_000, 0.985), (250, 2.0)])
def test_batch_size_does_not_change_the_random_search(budget: int, threshold: float) -> None:
    class FirstCoordinate:
        """Solved when x[0] > threshold * theta_max (0.985: probability 0.0075 per candidate)."""

        def __init__(self) -> None:
            self.seen = 0

        def evaluate(self, candidates):
            x0 = candidates[:, 0]
            first, self.seen = self.seen, self.seen + len(x0)
            return Evaluation(-x0, x0 > threshold, list(range(first, first + len(x0))))

    results = []
    for batch in (100, 1, 7):
        opt = RandomSearch(6, 1.0, np.random.default_rng(2024), batch=batch)
        results.append(run_search(opt, FirstCoordinate(), budget=budget))
    first = results[0]
    for other in results[1:]:
        assert other.evaluations == first.evaluations
        assert other.solved == first.solved
        np.testing.assert_array_equal(other.x_best, first.x_best)
        assert other.record_best == first.record_best
    if budget == 10_000:
        assert first.solved and 1 < first.evaluations < 10_000
        assert first.evaluations % 100 != 0  # it really stopped inside a batch of 100
    else:
        # never solved: the (100-batch) run cut its third batch to fit; still the same search
        assert not first.solved and first.evaluations == 250


# ----------------------------------------------------------------------------- natural gradient


def bandit_episodes(theta: float, s: float, n: int, seed: int):
    """One-step Gaussian bandit a ~ N(theta, s^2): actions and grad log pi w.r.t. (theta, s)."""
    a = theta + s * np.random.default_rng(seed).standard_normal(n)
    grads = np.column_stack([(a - theta) / s**2, ((a - theta) ** 2 - s**2) / s**3])
    return a, grads


def test_natural_gradient_quadratic_bandit_is_exact() -> None:
    # r = -(a - c)^2 is exactly linear in the compatible features (eps/s, (eps^2-1)/s):
    # r = -2 (theta - c) s^2 * g_theta - s^3 * g_s - ((theta - c)^2 + s^2),
    # so the regression returns the natural gradient F^-1 grad J and J itself, exactly.
    theta, s, c = 1.0, 0.7, 3.0
    a, grads = bandit_episodes(theta, s, 50, seed=1)
    v, baseline = natural_gradient(grads, -((a - c) ** 2))
    vanilla = np.array([-2 * (theta - c), -2 * s])  # dJ/dtheta, dJ/ds
    fisher = np.diag([1 / s**2, 2 / s**2])
    np.testing.assert_allclose(v, np.linalg.solve(fisher, vanilla), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(v, [-2 * (theta - c) * s**2, -(s**3)], rtol=1e-10)
    assert baseline == pytest.approx(-((theta - c) ** 2 + s**2), rel=1e-10)


@pytest.mark.slow
def test_natural_gradient_recovers_a_nonlinear_bandit_within_standard_errors() -> None:
    # r(a) = exp(-(a - c)^2 / 2) is not linear in the features; the regression is then
    # an estimate of F^-1 grad J with J = exp(-d^2 / (2 (1 + s^2))) / sqrt(1 + s^2).
    theta, s, c = 0.5, 0.8, 1.0
    d = theta - c
    q = 1 + s**2
    J = math.exp(-(d**2) / (2 * q)) / math.sqrt(q)
    grad = np.array([-d / q * J, J * (-s / q + d**2 * s / q**2)])

    # a finite-difference check of the analytic gradient
    def j_of(t: float, sd: float) -> float:
        return math.exp(-((t - c) ** 2) / (2 * (1 + sd**2))) / math.sqrt(1 + sd**2)

    h = 1e-6
    fd = [
        (j_of(theta + h, s) - j_of(theta - h, s)) / (2 * h),
        (j_of(theta, s + h) - j_of(theta, s - h)) / (2 * h),
    ]
    np.testing.assert_allclose(grad, fd, rtol=1e-6)
    expected = np.array([s**2 * grad[0], s**2 / 2 * grad[1]])  # F = diag(1/s^2, 2/s^2)

    batches = 40
    a, grads = bandit_episodes(theta, s, 200_000, seed=7)
    r = np.exp(-((a - c) ** 2) / 2)
    v, baseline = natural_gradient(grads, r)
    per_batch = np.array(
        [
            natural_gradient(g, rr)[0]
            for g, rr in zip(
                np.array_split(grads, batches), np.array_split(r, batches), strict=True
            )
        ]
    )
    se = per_batch.std(axis=0, ddof=1) / math.sqrt(batches)
    assert np.all(se < 0.01)  # a meaningful check, not a wide tolerance
    assert np.all(np.abs(v - expected) < 4 * se), (v, expected, se)
    assert baseline == pytest.approx(J, abs=0.01)


def test_natural_gradient_exactly_linear_returns() -> None:
    rng = np.random.default_rng(3)
    grads = rng.standard_normal((20, 7))
    coefficients = rng.standard_normal(7) * 10
    returns = grads @ coefficients + 42.5
    v, baseline = natural_gradient(grads, returns)
    np.testing.assert_allclose(v, coefficients, atol=1e-10)
    assert abs(baseline - 42.5) < 1e-10
    # the minimum number of episodes, P + 1, is enough
    v, baseline = natural_gradient(grads[:8], returns[:8])
    np.testing.assert_allclose(v, coefficients, atol=1e-9)
    assert abs(baseline - 42.5) < 1e-9


def test_natural_gradient_refuses_too_few_episodes_or_bad_shapes() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="at least 8"):
        natural_gradient(rng.standard_normal((7, 7)), rng.standard_normal(7))
    with pytest.raises(ValueError):
        natural_gradient(rng.standard_normal((10, 7)), rng.standard_normal(9))
    with pytest.raises(ValueError):
        natural_gradient(rng.standard_normal(10), rng.standard_normal(10))


# ----------------------------------------------------------------------------- EpisodicNAC


def hand_records(rng: np.random.Generator, episodes: int, returns=None):
    grads = rng.standard_normal((episodes, 7))
    steps = rng.integers(1, 200, episodes) if returns is None else returns
    return [(17, None)] + [(int(s), g) for s, g in zip(steps, grads, strict=True)], grads, steps


def test_enac_ask_rows() -> None:
    theta0 = np.arange(6.0) - 2.5
    nac = EpisodicNAC(theta0, 2.0, alpha=0.1, episodes=10)
    rows = nac.ask()
    assert rows.shape == (11, 7)
    np.testing.assert_array_equal(rows[:, :6], np.tile(theta0, (11, 1)))
    assert rows[0, 6] == 0.0  # the deterministic policy, whose fitness is reported
    np.testing.assert_array_equal(rows[1:, 6], np.full(10, 2.0))
    assert nac.step_size == 2.0 and nac.stop() == {}
    with pytest.raises(ValueError):
        EpisodicNAC(theta0, 2.0, alpha=0.1, episodes=7)  # n + 1 = 8 parameters with sigma
    for sigma0 in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            EpisodicNAC(theta0, sigma0, alpha=0.1, episodes=8)


def test_enac_tell_moves_by_alpha_times_the_natural_gradient() -> None:
    rng = np.random.default_rng(8)
    theta0 = rng.standard_normal(6)
    nac = EpisodicNAC(theta0, 5.0, alpha=0.01, episodes=12)
    records, grads, steps = hand_records(rng, 12)
    v, _ = natural_gradient(grads, np.asarray(steps, dtype=np.float64))
    candidates = nac.ask()
    nac.tell(candidates, -np.array([r[0] for r in records], dtype=float), records)
    np.testing.assert_allclose(nac.theta, theta0 + 0.01 * v[:6], rtol=1e-14, atol=1e-14)
    assert nac.sigma == pytest.approx(5.0 + 0.01 * v[6], rel=1e-14)
    assert nac.sigma > 0 and nac.updates == 1 and nac.skipped_updates == 0
    # the next ask uses the new parameters
    rows = nac.ask()
    np.testing.assert_array_equal(rows[0, :6], nac.theta)
    assert rows[1, 6] == nac.sigma


def test_enac_skips_non_finite_updates() -> None:
    rng = np.random.default_rng(1)
    theta0 = rng.standard_normal(6)
    for poison in ("nan grad", "inf grad", "nan return"):
        nac = EpisodicNAC(theta0, 1.0, alpha=0.1, episodes=8)
        records, grads, steps = hand_records(rng, 8)
        i = 3
        if poison == "nan grad":
            records[i] = (records[i][0], np.where(np.arange(7) == 2, np.nan, records[i][1]))
        elif poison == "inf grad":
            records[i] = (records[i][0], np.full(7, np.inf))
        else:
            records[i] = (math.nan, records[i][1])
        nac.tell(nac.ask(), np.zeros(9), records)
        assert nac.skipped_updates == 1 and nac.updates == 0, poison
        np.testing.assert_array_equal(nac.theta, theta0)
        assert nac.sigma == 1.0
    # a finite regression whose step overflows is skipped too
    nac = EpisodicNAC(theta0, 1.0, alpha=1e308, episodes=8)
    records, _, _ = hand_records(rng, 8)
    nac.tell(nac.ask(), np.zeros(9), records)
    assert nac.skipped_updates == 1
    np.testing.assert_array_equal(nac.theta, theta0)


def test_enac_sigma_is_floored() -> None:
    rng = np.random.default_rng(2)
    grads = rng.standard_normal((8, 7))
    returns = -1000.0 * grads[:, 6] + 50.0  # the natural gradient for sigma is -1000
    nac = EpisodicNAC(np.zeros(6), 2.0, alpha=0.1, episodes=8, sigma_floor=1e-3)
    records = [(0, None)] + [(r, g) for r, g in zip(returns, grads, strict=True)]
    nac.tell(nac.ask(), np.zeros(9), records)
    assert nac.sigma == 1e-3 and nac.updates == 1
    np.testing.assert_allclose(nac.theta, np.zeros(6), atol=1e-9)  # v_theta = 0 here
    assert np.all(nac.ask()[1:, 6] == 1e-3)


def _boxed(flat: bool) -> BoxedCMAES:
    return BoxedCMAES(
        np.zeros(6),
        0.001,
        np.random.SeedSequence(11),
        bound=50.0,
        max_redraws=10,
        popsize=6,
        honour_stop=False,
        flat_sigma_increase=flat,
    )


def test_flat_escape_multiplies_sigma_after_a_flat_generation_only() -> None:
    """purecmaes.m: best == ceil(0.7 lambda)-th best -> sigma *= exp(0.2 + cs/damps)."""
    # the 5th best of six (ceil(4.2)) ties the best in the first and third cases only
    cases = (
        ([-5.0] * 6, True),
        ([-9.0, -5, -5, -5, -5, -3], False),
        ([-9.0, -9, -9, -9, -9, -3], True),
    )
    for fitness, flat in cases:
        plain, escaping = _boxed(False), _boxed(True)
        for es in (plain, escaping):
            es.tell(es.ask(), np.array(fitness))
        adapt = plain.es.adapt_sigma
        factor = math.exp(0.2 + adapt.cs / adapt.damps)
        expected = factor if flat else 1.0
        assert escaping.step_size == pytest.approx(plain.step_size * expected, rel=1e-12)
        assert plain.flat_generations == escaping.flat_generations == int(flat)
    assert 1.5 < factor < 1.7  # 1.596 for n = 6, lambda = 6


def test_flat_escape_leaves_the_plateau_around_zero() -> None:
    """At sigma0 = 0.001 every candidate balances 5 steps; only the escape grows sigma."""
    from orlcli.experiments.doublepole import LinearPolicyEvaluator

    sigmas = {}
    for flat in (False, True):
        es = _boxed(flat)
        run_search(es, LinearPolicyEvaluator(), budget=120)
        sigmas[flat] = es.step_size
        assert es.flat_generations > 0
    assert sigmas[True] > 100 * sigmas[False]


# ----------------------------------------------------------------------------- compiled eNAC


@njit(cache=True)
def _kernel_normals(hi, lo, inc_hi, inc_lo, out):
    for i in range(out.size):
        hi, lo, out[i] = enac_kernel._normal(hi, lo, inc_hi, inc_lo)
    return hi, lo


@njit(cache=True)
def _kernel_skips(hi, lo, inc_hi, inc_lo, counts):
    for count in counts:
        hi, lo = enac_kernel._skip(hi, lo, inc_hi, inc_lo, count)
    return hi, lo


@pytest.mark.parametrize("seed", [0, 1, 2008, 2**32 - 1])
def test_kernel_first_normals_are_numpys(seed: int) -> None:
    """The first draws of the kernel's stream, with the tables of orlcli.algos.ziggurat,
    are numpy's ``Generator(PCG64(seed)).standard_normal``, bit for bit."""
    ours = np.random.Generator(np.random.PCG64(seed))
    out = np.empty(4096)
    state = _kernel_normals(*enac_kernel._words(ours), out)
    enac_kernel._set_state(ours, *state)
    numpys = np.random.Generator(np.random.PCG64(seed))
    assert out.tobytes() == numpys.standard_normal(4096).tobytes()
    assert ours.bit_generator.state == numpys.bit_generator.state


def test_ziggurat_tables_are_the_layers_of_the_normal_density() -> None:
    """numpy's tables: layer i's edge x_i = wi[i] 2^52 rises to the tail's start r, with
    fi[i] = exp(-x_i^2 / 2) and ki[i] = 2^52 x_(i-1) / x_i (the fast path's bound)."""
    from orlcli.algos import ziggurat

    x = ziggurat.wi_double * 2.0**52
    assert ziggurat.ki_double.dtype == np.uint64 and ziggurat.ki_double.shape == (256,)
    assert np.all(np.diff(x[1:]) > 0) and x[-1] == pytest.approx(ziggurat.ziggurat_nor_r)
    assert ziggurat.ziggurat_nor_inv_r == pytest.approx(1 / ziggurat.ziggurat_nor_r, rel=1e-15)
    np.testing.assert_allclose(ziggurat.fi_double[1:], np.exp(-0.5 * x[1:] ** 2), rtol=1e-14)
    assert ziggurat.fi_double[0] == 1.0 and ziggurat.ki_double[1] == 0
    bound = ziggurat.ki_double[2:].astype(np.float64) / 2.0**52
    np.testing.assert_allclose(bound, x[1:-1] / x[2:], rtol=1e-14)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_normals_are_numpys_stream(seed: int) -> None:
    """The compiled ziggurat over PCG64 draws numpy's standard normals, and skips as it does."""
    n = 1_000_000
    ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
    out = np.empty(n)
    enac_kernel._set_state(ours, *_kernel_normals(*enac_kernel._words(ours), out))
    expected = numpys.standard_normal(n)
    np.testing.assert_array_equal(out, expected)
    assert np.sum(np.abs(expected) > enac_kernel._NOR_R) > 100  # the tail branch ran
    assert ours.bit_generator.state == numpys.bit_generator.state
    # skipping n normals in random chunks leaves the generator where drawing them does
    counts = np.random.default_rng(seed + 10).integers(0, 2500, 2 * n // 2500)
    counts = counts[np.cumsum(counts) <= n]
    counts = np.append(counts, n - counts.sum())
    skipper = np.random.default_rng(seed)
    enac_kernel._set_state(skipper, *_kernel_skips(*enac_kernel._words(skipper), counts))
    assert skipper.bit_generator.state == numpys.bit_generator.state


def test_kernel_refuses_other_bit_generators() -> None:
    with pytest.raises(ValueError, match="PCG64"):
        run_enac_trial(np.zeros(6), 1.0, 0.1, 8, 10, np.random.Generator(np.random.MT19937(1)))


def _near_star(seed: int, scale: float = 0.04) -> np.ndarray:
    from orlcli.envs import doublepole

    return np.array(doublepole.THETA_STAR) + scale * np.random.default_rng(100 + seed).normal(
        size=6
    )


@pytest.mark.parametrize(
    ("start", "sigma0", "alpha", "episodes", "budget", "seed"),
    [
        ("zero", 10.0, 0.01, 8, 2000, 0),  # a paper setting: never solves
        ("zero", 0.1, 0.3, 8, 1000, 1),  # the last update is its deterministic episode only
        ("zero", 1.0, 0.3, 8, 1003, 2),  # sigma reaches its floor; the last update is cut
        ("zero", 100.0, 0.001, 12, 500, 3),
        ("zero", 1.0, 1e308, 8, 200, 4),  # every step overflows: all updates skipped
        ("zero", 5.0, 0.1, 8, 1, 5),
        ("zero", 5.0, 0.1, 8, 2, 5),
        ("star", 1.0, 0.01, 8, 300, 4),  # solves at episode 1 (deterministic)
        ("star", 1.0, 0.01, 8, 300, 6),  # solves at episode 29 (stochastic)
        ("star", 1.0, 0.01, 8, 300, 21),  # solves at episode 54 (the update's last one)
        ("star", 1.0, 0.01, 8, 300, 8),  # solves at episode 46 (deterministic)
        ("star", 1.0, 0.01, 30, 3000, 9),
    ],
)
@pytest.mark.parametrize("vectorised", [False, True])
def test_run_enac_trial_is_the_ask_tell_loop(
    start: str, sigma0: float, alpha: float, episodes: int, budget: int, seed: int, vectorised: bool
) -> None:
    """The compiled trial equals run_search over EpisodicNAC, bit for bit, noise included.

    Both ways of running an update's episodes: one at a time, and all together in lanes.
    """
    from orlcli.experiments.doublepole import LinearPolicyEvaluator, best_so_far_curve

    theta0 = np.zeros(6) if start == "zero" else _near_star(seed)
    numpys = np.random.default_rng(seed)
    nac = EpisodicNAC(theta0, sigma0, alpha, episodes)
    search = run_search(nac, LinearPolicyEvaluator(numpys), budget)
    ours = np.random.default_rng(seed)
    trial = run_enac_trial(theta0, sigma0, alpha, episodes, budget, ours, vectorised=vectorised)
    assert trial.solved == search.solved
    assert trial.episodes == search.evaluations
    assert trial.stop_reason == search.stop_reason
    assert trial.best_steps == search.record_best[0]
    assert trial.theta_best == tuple(float(v) for v in search.x_best[:6])
    assert trial.curve == best_so_far_curve([r[0] for r in search.records])
    assert (trial.updates, trial.skipped_updates) == (nac.updates, nac.skipped_updates)
    assert ours.bit_generator.state == numpys.bit_generator.state
    if alpha == 1e308:
        assert trial.skipped_updates > 0 and trial.updates == 0
    if start == "star" and seed != 9:
        assert trial.solved


def test_run_enac_trial_refuses_bad_arguments() -> None:
    rng = np.random.default_rng(0)
    for kwargs in (
        {"theta0": np.zeros(5)},
        {"sigma0": 0.0},
        {"sigma0": math.inf},
        {"episodes": 7},
        {"budget": 0},
        {"sigma_floor": 0.0},
    ):
        args = {"theta0": np.zeros(6), "sigma0": 1.0, "alpha": 0.1, "episodes": 8, "budget": 9}
        with pytest.raises(ValueError):
            run_enac_trial(**{**args, **kwargs}, noise_rng=rng)

"""The double-pole sweep engine: config, seeds, trials replayed in the kernel, summaries, stats."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from orltest import MemoryLog
from scipy import stats

from orlcli.envs import doublepole
from orlcli.errors import ConfigError
from orlcli.experiments.doublepole import (
    DoublePoleConfig,
    LinearPolicyEvaluator,
    Setting,
    TrialResult,
    best_so_far_curve,
    curve_values,
    episode_grid,
    run_doublepole,
    run_trial,
    trial_specs,
)
from orlcli.experiments.published import paper_successes
from orlcli.records import from_json, to_json
from orlcli.stats import two_proportions, wilson_interval


def spec_of(optimizer: str, value: float, seed: int, trial: int = 1, **kw):
    lists = {"cma": "sigma0", "random": "theta_max", "nac": "alpha"}
    extra = {lists[optimizer]: (value,)}
    if optimizer == "nac":
        extra["nac_sigma"] = (kw.pop("nac_sigma", 1.0),)
    config = DoublePoleConfig(optimizers=(optimizer,), seed=seed, trials=trial, **extra, **kw)
    return trial_specs(config)[trial - 1]


# ----------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"optimizers": ()}, "optimizer"),
        ({"optimizers": ("foo",)}, "optimizer"),
        ({"optimizers": ("cma", "cma")}, "optimizer"),
        ({"sigma0": ()}, "sigma0"),
        ({"sigma0": (0.0,)}, "sigma0"),
        ({"sigma0": (-1.0,)}, "sigma0"),
        ({"sigma0": (1.0, math.nan)}, "sigma0"),
        ({"sigma0": (1.0, 1.0)}, "sigma0"),
        ({"theta_max": ()}, "theta_max"),
        ({"theta_max": (0.0,)}, "theta_max"),
        ({"theta_max": (-5.0,)}, "theta_max"),
        ({"theta_max": (5.0, 10.0, 5.0)}, "theta_max"),
        # equal to 6 significant digits: they would share one label, seed stream and resume key
        ({"sigma0": (1.0000001, 1.0000002)}, "sigma0"),
        ({"nac_sigma": (0.1, 0.10000001)}, "nac_sigma"),
        ({"alpha": ()}, "alpha"),
        ({"alpha": (0.0,)}, "alpha"),
        ({"alpha": (0.1, 0.1)}, "alpha"),
        ({"nac_sigma": (0.0,)}, "nac_sigma"),
        ({"nac_sigma": ()}, "nac_sigma"),
        ({"nac_episodes": 7}, "nac_episodes"),
        ({"start_radius": -0.1}, "start_radius"),
        ({"trials": 0}, "trials"),
        ({"budget": 0}, "budget"),
        ({"max_redraws": -1}, "max_redraws"),
        ({"seed": -1}, "seed"),
    ],
)
def test_config_rejects_bad_values_naming_the_field(kwargs, field) -> None:
    with pytest.raises(ConfigError) as info:
        DoublePoleConfig(**kwargs)
    assert info.value.field == field


def test_config_defaults_are_the_papers_grid() -> None:
    config = DoublePoleConfig()
    assert config.optimizers == ("cma", "random")
    assert config.sigma0 == (0.001, 0.01, 0.1, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 50.0)
    assert config.theta_max[4:] == (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 50.0)
    assert config.trials == 500
    assert config.budget == 10000
    assert config.nac_episodes == 8
    assert config.settings_count == 10 + 12
    nac = DoublePoleConfig(optimizers=("nac",), alpha=(0.1, 0.3), nac_sigma=(1, 5, 10))
    assert nac.optimizers == ("nac",)
    assert [(s.value, s.nac_sigma) for s in nac.settings] == [
        (a, s) for a in (0.1, 0.3) for s in (1.0, 5.0, 10.0)
    ]
    assert nac.settings[0].label == "nac alpha=0.1 nac_sigma=1"


# ----------------------------------------------------------------------------- seeds and trials


def test_trial_seeds_differ_and_a_setting_does_not_depend_on_its_neighbours() -> None:
    both = DoublePoleConfig(
        optimizers=("cma", "random", "nac"),
        sigma0=(0.1, 1.0),
        theta_max=(1.0, 5.0),
        alpha=(0.1,),
        nac_sigma=(1.0,),
        trials=4,
        seed=3,
    )
    specs = trial_specs(both)
    assert len(specs) == 5 * 4
    seeds = [s.seed for s in specs]
    assert len(set(seeds)) == len(seeds)  # across trials and across settings (even 1.0 vs 1.0)
    assert [(s.setting.label, s.trial) for s in specs[:5]] == [
        ("cma sigma0=0.1", 1),
        ("cma sigma0=0.1", 2),
        ("cma sigma0=0.1", 3),
        ("cma sigma0=0.1", 4),
        ("cma sigma0=1", 1),
    ]
    alone = trial_specs(
        DoublePoleConfig(optimizers=("random",), theta_max=(5.0,), trials=4, seed=3)
    )
    beside = [s for s in specs if s.setting == Setting("random", 5.0)]
    assert alone == beside
    # a different run seed gives different trials
    other = trial_specs(
        DoublePoleConfig(optimizers=("random",), theta_max=(5.0,), trials=4, seed=4)
    )
    assert not {s.seed for s in other} & {s.seed for s in alone}
    # more trials extend the list without changing the first ones
    more = trial_specs(DoublePoleConfig(optimizers=("random",), theta_max=(5.0,), trials=6, seed=3))
    assert more[:4] == alone


@pytest.mark.parametrize(
    ("optimizer", "value"), [("cma", 1.0), ("cma", 50.0), ("random", 5.0), ("nac", 0.1)]
)
def test_run_trial_is_deterministic(optimizer: str, value: float) -> None:
    spec = spec_of(optimizer, value, seed=0, trial=2, budget=400)
    first, second = run_trial(spec), run_trial(spec)
    assert first == second
    assert first.trial == 2
    assert first.seed == spec.seed
    assert first.optimizer == optimizer
    assert 1 <= first.episodes <= 400
    if not first.solved:
        assert first.episodes == 400 or first.stop_reason.startswith("pycma:")
    # a different trial of the same setting is a different search
    other = run_trial(spec_of(optimizer, value, seed=0, trial=1, budget=400))
    assert other.seed != first.seed
    assert other.theta_best != first.theta_best or optimizer == "nac"


def test_cma_trials_replay_in_the_kernel() -> None:
    # seed 5: trials 2 and 3 of sigma0 = 1 solve within a few hundred episodes, with the
    # paper's CMA-ES (no active update), and so does trial 1
    config = DoublePoleConfig(optimizers=("cma",), sigma0=(1.0,), trials=3, budget=10000, seed=5)
    results = [run_trial(s) for s in trial_specs(config)]
    assert [(r.solved, r.episodes) for r in results] == [(True, 314), (True, 390), (True, 469)]
    for r in results[1:]:
        theta = np.array(r.theta_best)
        assert r.best_steps == 1000
        assert r.stop_reason == "solved"
        assert doublepole.episode_length(theta) == 1000
        assert np.all(np.abs(theta) <= doublepole.BOX)
        assert r.curve[-1] == (r.episodes, 1000)  # the solving episode is the last one
        assert r.redraws == 0
        assert r.fallbacks == 0
    # seed 0, trial 2 does not solve and pycma stops it (cma_stop=True): its best policy
    # still balances exactly best_steps
    unsolved = run_trial(spec_of("cma", 1.0, seed=0, trial=2, budget=10000, cma_stop=True))
    assert not unsolved.solved
    assert unsolved.best_steps < 1000
    assert doublepole.episode_length(np.array(unsolved.theta_best)) == unsolved.best_steps
    assert unsolved.curve[-1][1] == unsolved.best_steps
    assert unsolved.stop_reason.startswith("pycma:")
    assert unsolved.episodes < 10000


def test_cma_sigma0_50_redraws_and_no_stop_runs_the_budget() -> None:
    spec = spec_of("cma", 50.0, seed=2, trial=1, budget=300, cma_stop=False)
    r = run_trial(spec)
    assert r.redraws > 0  # sigma0 = 50 draws most first candidates outside [-50, 50]^6
    assert np.all(np.abs(r.theta_best) <= doublepole.BOX)
    assert doublepole.episode_length(np.array(r.theta_best)) == r.best_steps
    if not r.solved:
        assert r.episodes == 300
        assert r.stop_reason == "budget"


def test_random_trials_replay_in_the_kernel() -> None:
    config = DoublePoleConfig(optimizers=("random",), theta_max=(5.0,), trials=3, seed=1)
    results = [run_trial(s) for s in trial_specs(config)]
    # seed 1: trial 1 solves at episode 14, the others use the whole budget
    assert [r.solved for r in results] == [True, False, False]
    assert results[0].episodes == 14
    for r in results:
        theta = np.array(r.theta_best)
        assert np.all(np.abs(theta) <= 5.0)
        assert doublepole.episode_length(theta) == r.best_steps
        if not r.solved:
            assert r.episodes == 10000
            assert r.stop_reason == "budget"


def test_nac_trial_counts_every_episode_and_replays() -> None:
    r = run_trial(spec_of("nac", 0.1, seed=0, trial=1, budget=95, nac_sigma=1.0))
    # each update: 1 deterministic + 8 stochastic episodes; 95 = 10 * 9 + 5
    assert r.episodes == 95 or r.solved
    assert r.redraws == 0
    assert r.fallbacks == 0
    assert len(r.theta_best) == 6
    # the best record may be a stochastic episode; its mean policy replays to at most 1000
    assert 1 <= r.best_steps <= 1000
    near = run_trial(spec_of("nac", 0.01, seed=0, budget=45, start_radius=0.0, nac_sigma=1.0))
    # started exactly at theta*, the first (deterministic) episode balances 1000 steps
    assert near.solved
    assert near.episodes == 1
    np.testing.assert_allclose(near.theta_best, doublepole.THETA_STAR)


def ask_tell_nac_trial(spec) -> TrialResult:
    """The eNAC trial as the engine ran it before the compiled loop: run_search over
    EpisodicNAC and LinearPolicyEvaluator, seeded as run_trial seeds it."""
    from orlcli.algos.enac import EpisodicNAC
    from orlcli.algos.search import run_search
    from orlcli.experiments.doublepole import uniform_in_ball
    from orlcli.seeding import generator

    _opt_seq, noise_seq, start_seq = np.random.SeedSequence(spec.seed).spawn(3)
    theta0 = np.zeros(doublepole.N_STATE)
    if spec.start_radius is not None:
        center = np.array(doublepole.THETA_STAR)
        theta0 = uniform_in_ball(generator(start_seq), center, spec.start_radius)
    optimizer = EpisodicNAC(theta0, spec.setting.nac_sigma, spec.setting.value, spec.nac_episodes)
    evaluator = LinearPolicyEvaluator(generator(noise_seq))
    search = run_search(optimizer, evaluator, spec.budget)
    return TrialResult(
        optimizer="nac",
        value=spec.setting.value,
        nac_sigma=spec.setting.nac_sigma,
        trial=spec.trial,
        seed=spec.seed,
        solved=search.solved,
        episodes=search.evaluations,
        best_steps=int(search.record_best[0]),
        theta_best=tuple(float(v) for v in search.x_best[: doublepole.N_STATE]),
        stop_reason=search.stop_reason,
        redraws=0,
        fallbacks=0,
        flat_generations=0,
        skipped_updates=optimizer.skipped_updates,
        curve=best_so_far_curve([r[0] for r in search.records]),
    )


def assert_nac_trials_equal_the_ask_tell_loop(config: DoublePoleConfig) -> list[TrialResult]:
    results = []
    for spec in trial_specs(config):
        result = run_trial(spec)
        assert result == ask_tell_nac_trial(spec), spec.key
        results.append(result)
    return results


def test_nac_trials_equal_the_ask_tell_loop() -> None:
    """The compiled trial gives every field of the ask/tell engine's, bit for bit."""
    # Fig. 1d: the start near theta*, where trials solve (seed 2025: five of the first
    # twelve, at episodes 19, 91, 77, 10 and 10)
    fig1d = DoublePoleConfig(
        optimizers=("nac",),
        alpha=(0.01,),
        nac_sigma=(1.0,),
        start_radius=0.1,
        trials=12,
        budget=1000,
        seed=2025,
    )
    results = assert_nac_trials_equal_the_ask_tell_loop(fig1d)
    solved_at = {r.episodes for r in results if r.solved}
    assert {10, 77} <= solved_at  # by an update's deterministic episode, and a stochastic one
    grid = DoublePoleConfig(
        optimizers=("nac",),
        alpha=(0.001, 0.3),
        nac_sigma=(0.1, 100.0),
        trials=2,
        budget=400,
        nac_episodes=9,
        seed=5,
    )
    assert_nac_trials_equal_the_ask_tell_loop(grid)


@pytest.mark.slow
def test_nac_trials_equal_the_ask_tell_loop_on_the_paper_grid() -> None:
    """Every paper eNAC setting at the full budget, and Fig. 1d's forty first trials."""
    grid = DoublePoleConfig(optimizers=("nac",), trials=1, seed=2025)
    results = assert_nac_trials_equal_the_ask_tell_loop(grid)
    assert len(results) == 40
    fig1d = DoublePoleConfig(
        optimizers=("nac",), alpha=(0.01,), nac_sigma=(1.0,), start_radius=0.1, trials=40, seed=7
    )
    results = assert_nac_trials_equal_the_ask_tell_loop(fig1d)
    assert 5 <= sum(r.solved for r in results) < 40


# ----------------------------------------------------------------------------- evaluator


def test_linear_policy_evaluator_matches_the_kernel() -> None:
    rng = np.random.default_rng(0)
    thetas = rng.uniform(-20, 20, size=(8, 6))
    thetas[3] = doublepole.THETA_STAR
    result = LinearPolicyEvaluator().evaluate(thetas)
    steps = doublepole.rollout_linear(thetas)
    np.testing.assert_array_equal(result.fitness, -steps.astype(float))
    np.testing.assert_array_equal(result.solved, steps >= 1000)
    assert result.solved[3]
    assert [r for r in result.records] == [(int(s), None) for s in steps]

    # 7 columns: sigma 0 rows are the deterministic policy, others stochastic
    sigmas = np.array([0.0, 1.0, 0.0, 5.0, 0.0, 0.5, 2.0, 0.0])
    candidates = np.column_stack([thetas, sigmas])
    mixed = LinearPolicyEvaluator(np.random.default_rng(5)).evaluate(candidates)
    zero = sigmas == 0
    np.testing.assert_array_equal(-mixed.fitness[zero], steps[zero])
    assert all(mixed.records[i][1] is None for i in np.flatnonzero(zero))
    noise = np.random.default_rng(5).standard_normal((int((~zero).sum()), doublepole.MAX_STEPS))
    n, g = doublepole.stochastic_rollouts(thetas[~zero], sigmas[~zero], noise)
    np.testing.assert_array_equal(-mixed.fitness[~zero], n)
    for row, i in enumerate(np.flatnonzero(~zero)):
        assert mixed.records[i][0] == n[row]
        np.testing.assert_array_equal(mixed.records[i][1], g[row])


# ----------------------------------------------------------------------------- curves


def test_best_so_far_curve_and_curve_values() -> None:
    assert best_so_far_curve([3, 1, 5, 5, 7, 2]) == ((1, 3), (3, 5), (5, 7))
    assert best_so_far_curve([]) == ()
    assert best_so_far_curve([0, 0, 4]) == ((3, 4),)
    curve = ((1, 3), (3, 5), (5, 7))
    grid = np.array([1, 2, 3, 4, 5, 10])
    np.testing.assert_array_equal(curve_values(curve, grid), [3, 3, 5, 5, 7, 7])
    np.testing.assert_array_equal(
        curve_values(((2, 4), (6, 9)), np.array([1, 2, 5, 6])), [0, 4, 4, 9]
    )
    np.testing.assert_array_equal(curve_values((), np.array([1, 5])), [0, 0])
    grid = episode_grid(10000)
    assert grid[0] == 1
    assert grid[-1] == 10000
    assert np.all(np.diff(grid) > 0)
    assert len(grid) <= 200
    np.testing.assert_array_equal(episode_grid(5), [1, 2, 3, 4, 5])


# ----------------------------------------------------------------------------- statistics


@pytest.mark.parametrize(("k", "n"), [(0, 20), (10, 20), (1, 500), (171, 500), (500, 500), (3, 7)])
def test_wilson_interval_inverts_the_score_test(k: int, n: int) -> None:
    low, high = wilson_interval(k, n)
    z = stats.norm.ppf(0.975)
    p = k / n
    # each bound is a p0 at which the score statistic |p - p0| / sqrt(p0 (1 - p0) / n) is z
    for bound in (low, high):
        if 0 < bound < 1:
            assert abs(p - bound) / math.sqrt(bound * (1 - bound) / n) == pytest.approx(z, rel=1e-9)
        else:
            assert bound == (0.0 if bound == low else 1.0)
            assert p in (0.0, 1.0)
    assert low <= p <= high


@pytest.mark.parametrize("n", [1, 3, 7, 20, 500])
def test_wilson_interval_is_exactly_0_or_1_at_the_ends(n: int) -> None:
    # centre - half is 0 in exact arithmetic at 0 successes, but rounds to ~1e-17
    assert wilson_interval(0, n)[0] == 0.0
    assert wilson_interval(n, n)[1] == 1.0


def test_wilson_interval_textbook_values() -> None:
    low, high = wilson_interval(0, 20)
    assert low == 0.0
    assert high == pytest.approx(0.1611, abs=1e-4)
    low, high = wilson_interval(10, 20)
    assert (low, high) == (pytest.approx(0.2993, abs=1e-4), pytest.approx(0.7007, abs=1e-4))
    with pytest.raises(ValueError, match="need 0 <= successes <= n"):
        wilson_interval(5, 4)
    with pytest.raises(ValueError, match="n >= 1"):
        wilson_interval(0, 0)


@pytest.mark.parametrize(
    ("a", "na", "b", "nb"),
    [(224, 500, 171, 500), (3, 10, 7, 12), (0, 5, 4, 5), (151, 500, 20, 500)],
)
def test_two_proportions_equals_scipy(a: int, na: int, b: int, nb: int) -> None:
    chi2, chi2_p, fisher_p = two_proportions(a, na, b, nb)
    table = [[a, na - a], [b, nb - b]]
    expected = stats.chi2_contingency(table, correction=False)
    assert chi2 == pytest.approx(expected[0], rel=1e-12)
    assert chi2_p == pytest.approx(expected[1], rel=1e-12)
    assert fisher_p == pytest.approx(stats.fisher_exact(table)[1], rel=1e-12)
    # Pearson's statistic by hand: n (ad - bc)^2 / (row and column totals)
    c, d = na - a, nb - b
    n = na + nb
    by_hand = n * (a * d - c * b) ** 2 / (na * nb * (a + b) * (c + d))
    assert chi2 == pytest.approx(by_hand, rel=1e-12)


def test_two_proportions_without_a_chi_square() -> None:
    assert two_proportions(0, 10, 0, 12) == (None, None, 1.0)
    assert two_proportions(10, 10, 12, 12) == (None, None, 1.0)


def test_paper_successes() -> None:
    assert paper_successes("cma", 0.001, None) == 151
    assert paper_successes("cma", 1.0, None) == 224
    assert paper_successes("cma", 50.0, None) == 161
    assert paper_successes("cma", 5.0, None) is None  # illegible in the damaged table
    assert paper_successes("cma", 25.0, None) is None
    assert paper_successes("cma", 2.0, None) is None
    assert paper_successes("random", 0.001, None) == 0
    assert paper_successes("random", 5.0, None) == 171
    assert paper_successes("random", 15.0, None) == 191
    assert paper_successes("random", 50.0, None) == 20
    assert paper_successes("random", 40.0, None) is None
    assert paper_successes("nac", 0.001, 100.0) == 1
    assert paper_successes("nac", 0.01, 50.0) == 2
    assert paper_successes("nac", 0.1, 1.0) == 0
    assert paper_successes("nac", 0.2, 1.0) is None
    assert paper_successes("nac", 0.1, 2.0) is None


# ----------------------------------------------------------------------------- the sweep


def test_run_doublepole_summaries_agree_with_the_trials_and_reuse_done_ones() -> None:
    config = DoublePoleConfig(
        optimizers=("cma", "random"), sigma0=(1.0,), theta_max=(5.0, 1.0), trials=3, seed=1,
        budget=10000,
    )  # fmt: skip
    log = MemoryLog()
    result = run_doublepole(config, workers=1, log=log)
    assert len(result.trials) == 9
    # every task went to the log as it finished, keyed as the tasks are: the CMA-ES
    # trials as one batch of the batched engine, each random-search trial alone
    from orlcli.experiments.doublepole import BatchResult, task_specs

    keys = [t.key for t in task_specs(config)]
    assert keys[0] == "cma sigma0=1 #1-3"
    assert keys[1:] == [s.key for s in trial_specs(config)[3:]]
    assert sorted(log.appended) == sorted(keys)
    assert log.appended[keys[0]] == to_json(BatchResult(result.trials[:3]))
    assert all(log.appended[t.key] == to_json(t) for t in result.trials[3:])
    assert [s.label for s in result.settings] == [
        "cma sigma0=1",
        "random theta_max=5",
        "random theta_max=1",
    ]
    for row in result.settings:
        mine = [t for t in result.trials if t.setting.label == row.label]
        assert row.trials == 3
        assert row.successes == sum(t.solved for t in mine)
        assert row.success_rate == row.successes / 3
        assert (row.ci_low, row.ci_high) == wilson_interval(row.successes, 3)
        assert row.paper_successes == paper_successes(row.optimizer, row.value, None)
        assert row.paper_rate == row.paper_successes / 500
        assert row.paper_p_value == pytest.approx(
            stats.fisher_exact([[row.successes, 3 - row.successes],
                                [row.paper_successes, 500 - row.paper_successes]])[1]
        )  # fmt: skip
        assert row.best_steps_median == np.median([t.best_steps for t in mine])
    # seed 1: CMA-ES (the paper's, without active update) solves all three
    assert [s.successes for s in result.settings] == [3, 1, 0]
    assert [(c.cma_value, c.other, c.other_value) for c in result.comparisons] == [
        (1.0, "random", 5.0),
        (1.0, "random", 1.0),
    ]
    first = result.comparisons[0]
    assert first.fisher_p_value == pytest.approx(stats.fisher_exact([[3, 0], [1, 2]])[1])
    assert first.better == "neither"  # 3 trials cannot tell them apart
    curve = result.curves[0]
    assert curve.episodes[-1] == 10000
    assert curve.median[-1] == np.median([t.best_steps for t in result.trials[:3]])
    # tasks already in the log are taken as they are and not rerun
    marked = [dataclasses.replace(t, stop_reason="logged") for t in result.trials[:4]]
    resumed = MemoryLog(
        {keys[0]: to_json(BatchResult(tuple(marked[:3]))), keys[1]: to_json(marked[3])}
    )
    again = run_doublepole(config, workers=1, log=resumed)
    assert sorted(resumed.appended) == sorted(keys[2:])
    assert again.trials[:4] == tuple(marked)
    assert again.trials[4:] == result.trials[4:]
    assert again.settings == result.settings


def test_a_start_radius_run_has_no_paper_count() -> None:
    """The paper's eNAC counts start at theta = 0; Fig. 1d's start near theta* has none."""
    config = DoublePoleConfig(
        optimizers=("nac",), alpha=(0.01,), nac_sigma=(1.0,), trials=2, budget=18, seed=3
    )
    plain = run_doublepole(config, workers=1).settings[0]
    assert plain.paper_successes == 0
    assert plain.paper_p_value is not None
    near = dataclasses.replace(config, start_radius=0.1)
    row = run_doublepole(near, workers=1).settings[0]
    assert (row.paper_successes, row.paper_rate, row.paper_p_value) == (None, None, None)


# ----------------------------------------------------------------------------- records


def test_a_trial_round_trips_through_the_log_json() -> None:
    for spec in trial_specs(
        DoublePoleConfig(
            optimizers=("cma", "nac"), sigma0=(1.0,), alpha=(0.1,), nac_sigma=(1.0,), trials=1,
            budget=60, seed=2,
        )
    ):  # fmt: skip
        trial = run_trial(spec)
        back = from_json(TrialResult, json.loads(json.dumps(to_json(trial))))
        assert back == trial
        assert back.key == spec.key
        assert isinstance(back.theta_best, tuple)
        assert isinstance(back.curve[0], tuple)
    with pytest.raises((KeyError, TypeError, ValueError)):
        from_json(TrialResult, {**to_json(trial), "episodes": "many"})


def test_tables_have_the_columns_of_the_csv_files() -> None:
    config = DoublePoleConfig(
        optimizers=("cma", "nac"), sigma0=(1.0,), alpha=(0.1,), nac_sigma=(1.0,), trials=2,
        budget=30, seed=2,
    )  # fmt: skip
    result = run_doublepole(config)
    tables = {t.file: t for t in result.tables()}
    assert list(tables) == ["table1.csv", "comparisons.csv", "trials.csv", "curves.csv"]
    assert tables["table1.csv"].header[:6] == (
        "optimizer", "parameter", "value", "nac_sigma", "label", "trials",
    )  # fmt: skip
    assert tables["trials.csv"].header == (
        "optimizer", "value", "nac_sigma", "trial", "seed", "solved", "episodes", "best_steps",
        "stop_reason", "redraws", "fallbacks", "flat_generations", "skipped_updates",
        *[f"theta_{i}" for i in range(1, 7)],
    )  # fmt: skip
    assert tables["curves.csv"].header == (
        "optimizer", "parameter", "value", "nac_sigma", "episode", "median", "q25", "q75",
    )  # fmt: skip
    first = result.trials[0]
    row = next(tables["trials.csv"].rows())
    assert row == (
        first.optimizer, first.value, first.nac_sigma, first.trial, first.seed, first.solved,
        first.episodes, first.best_steps, first.stop_reason, first.redraws, first.fallbacks,
        first.flat_generations, first.skipped_updates, *first.theta_best,
    )  # fmt: skip
    curve = result.curves[1]
    points = [r for r in tables["curves.csv"].rows() if r[0] == "nac"]
    assert [p[4:] for p in points] == list(
        zip(curve.episodes, curve.median, curve.q25, curve.q75, strict=True)
    )
    assert all(p[:4] == ("nac", "alpha", 0.1, 1.0) for p in points)
    # CMA-ES alone has nothing to be compared with: no comparisons.csv
    alone = run_doublepole(dataclasses.replace(config, optimizers=("cma",)))
    assert [t.file for t in alone.tables()] == ["table1.csv", "trials.csv", "curves.csv"]
    assert alone.results()["comparisons"] == []


# ----------------------------------------------------------------------------- CMA-ES engines


@pytest.mark.parametrize(
    ("kwargs", "engine"),
    [
        ({}, "batch"),
        ({"cma_active": True}, "pycma"),
        ({"cma_stop": True}, "pycma"),
        ({"cma_engine": "pycma"}, "pycma"),
        ({"cma_engine": "batch", "flat_escape": True}, "batch"),
    ],
)
def test_the_cma_engine_is_batch_unless_pycma_is_needed(kwargs, engine) -> None:
    config = DoublePoleConfig(**kwargs)
    assert config.cma_engine == engine
    assert config.cma_active == kwargs.get("cma_active", False)  # the paper's CMA-ES: no active


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"cma_engine": "shark"}, "cma_engine"),
        ({"cma_engine": "batch", "cma_active": True}, "cma_active"),
        ({"cma_engine": "batch", "cma_stop": True}, "cma_stop"),
    ],
)
def test_the_batched_engine_refuses_what_only_pycma_has(kwargs, field) -> None:
    with pytest.raises(ConfigError) as info:
        DoublePoleConfig(**kwargs)
    assert info.value.field == field


@pytest.mark.slow
def test_batched_trials_do_not_depend_on_their_batch_and_keep_the_protocol() -> None:
    """A trial of the batched engine is the same alone (run_trial) and in a batch of 12."""
    from orlcli.experiments.doublepole import CMA_CHUNK, TrialBatch, run_batch, task_specs

    config = DoublePoleConfig(optimizers=("cma",), sigma0=(1.0, 50.0), trials=12, budget=600)
    tasks = task_specs(config)
    assert [len(t.trials) for t in tasks] == [12, 12]
    assert all(isinstance(t, TrialBatch) for t in tasks)
    assert tasks[0].key == "cma sigma0=1 #1-12"
    together = [t for task in tasks for t in run_batch(task).trials]
    assert [t.key for t in together] == [s.key for s in trial_specs(config)]
    for spec, trial in zip(trial_specs(config), together, strict=True):
        alone = run_trial(spec)
        assert alone == trial, spec.key
        assert trial.stop_reason == ("solved" if trial.solved else "budget")
        assert trial.episodes == 600 or trial.solved
        theta = np.array(trial.theta_best)
        assert np.all(np.abs(theta) <= doublepole.BOX)
        assert doublepole.episode_length(theta) == trial.best_steps  # the best replays
        assert trial.curve[-1][1] == trial.best_steps
        assert trial.curve[0][0] == 1
    wide = [t for t in together if t.value == 50.0]
    assert sum(t.redraws for t in wide) > 0  # sigma0 = 50 draws most candidates outside
    # a setting of 500 trials is two tasks of CMA_CHUNK
    paper = DoublePoleConfig(optimizers=("cma", "random"), sigma0=(1.0,), theta_max=(5.0,))
    many = task_specs(paper)
    batches = [t for t in many if isinstance(t, TrialBatch)]
    assert [len(b.trials) for b in batches] == [CMA_CHUNK] * 2
    assert batches[-1].key == "cma sigma0=1 #251-500"
    assert len(many) == 2 + 500


def test_a_batched_run_resumes_from_the_log_of_its_batches() -> None:
    from orlcli.experiments.doublepole import BatchResult, task_specs

    config = DoublePoleConfig(
        optimizers=("cma", "random"), sigma0=(1.0,), theta_max=(5.0,), trials=3, budget=300
    )
    log = MemoryLog()
    result = run_doublepole(config, log=log)
    keys = [t.key for t in task_specs(config)]
    assert sorted(log.appended) == sorted(keys)
    assert keys[0] == "cma sigma0=1 #1-3"
    assert "random theta_max=5 #1" in keys
    batch = from_json(BatchResult, json.loads(json.dumps(log.appended[keys[0]])))
    assert batch.trials == result.trials[:3]
    again = run_doublepole(config, log=MemoryLog(log.appended))
    assert again.trials == result.trials


def test_the_pycma_engine_with_active_update_is_the_old_engine() -> None:
    """``cma_active=True`` (pycma) is the CMA-ES that ran before the paper's default: the
    docs' From Python example solved all three trials with it (seed 1)."""
    config = DoublePoleConfig(optimizers=("cma",), sigma0=(1.0,), trials=3, seed=1, cma_active=True)
    assert config.cma_engine == "pycma"
    assert [r.solved for r in (run_trial(s) for s in trial_specs(config))] == [True] * 3


@pytest.mark.slow
def test_the_batched_engine_matches_pycma_without_active_update_in_distribution() -> None:
    """150 trials per sigma0 in {0.1, 1, 10} for each engine, on independent seeds (1 for
    pycma, 2 for the batched engine), with a budget of 2000 episodes instead of 10000 (the
    same protocol for both, to keep the test to about a minute on two cores): success
    counts agree (Fisher's exact test, p > 0.01) and so do the episodes to success of the
    solved trials (Mann-Whitney U, p > 0.01)."""
    trials = 150
    base = dict(optimizers=("cma",), sigma0=(0.1, 1.0, 10.0), trials=trials, budget=2000)
    pycma = run_doublepole(DoublePoleConfig(**base, seed=1, cma_engine="pycma"), workers=2)
    batch = run_doublepole(DoublePoleConfig(**base, seed=2), workers=2)
    report = []
    for ours, theirs in zip(batch.settings, pycma.settings, strict=True):
        fisher = two_proportions(ours.successes, trials, theirs.successes, trials)[2]
        solved = [
            [t.episodes for t in r.trials if t.solved and t.value == ours.value]
            for r in (batch, pycma)
        ]
        mann_whitney = stats.mannwhitneyu(*solved).pvalue
        report.append((ours.value, ours.successes, theirs.successes, fisher, mann_whitney))
    print("sigma0, batch successes, pycma successes, Fisher p, Mann-Whitney p:", report)
    for _value, _ours, _theirs, fisher, mann_whitney in report:
        assert fisher > 0.01, report
        assert mann_whitney > 0.01, report

"""The neuroevolution engine: config checks, seeds, the trial protocol, statistics, replays."""

from __future__ import annotations

import math

import numpy as np
import pytest
from orltest import gymnasium_episode
from scipy import stats

from orlcli.envs import cartpole
from orlcli.errors import ConfigError
from orlcli.experiments import neuroevo as ne
from orlcli.records import from_json, to_json
from orlcli.stats import mean_ci, median_ci


def replay_in_gymnasium(vector, bias: bool, seed: int) -> int:
    """Steps balanced in a plain gymnasium CartPole-v1 loop with the torch policy."""
    return gymnasium_episode(vector, bias, seed).steps


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"budget": 0}, "budget"),
        ({"trials": 0}, "trials"),
        ({"test_episodes": 0}, "test_episodes"),
        ({"start": "sideways"}, "start"),
        ({"sigma0": 0.0}, "sigma0"),
        ({"sigma0": math.inf}, "sigma0"),
        ({"sigma0": math.nan}, "sigma0"),
        ({"sigma0": 1e308}, "sigma0"),  # pycma used to fail an assertion (exit 1)
        ({"sigma0": 1000.5}, "sigma0"),
        ({"popsize": 1}, "popsize"),
    ],
)
def test_config_rejects(kwargs, field) -> None:
    with pytest.raises(ConfigError) as info:
        ne.NeuroevoConfig(**kwargs)
    assert info.value.field == field


def test_sigma0_upper_end_is_accepted_and_runs() -> None:
    config = ne.NeuroevoConfig(sigma0=1e3, trials=1, budget=30, test_episodes=2)
    r = ne.run_trial(ne.trial_specs(config)[0])
    assert r.evaluations <= 30


def test_config_defaults_follow_the_notebook() -> None:
    c = ne.NeuroevoConfig(start="fixed")
    assert c.start is ne.StartMode.FIXED
    d = ne.NeuroevoConfig()
    assert (d.sigma0, d.init_std, d.budget, d.trials, d.test_episodes) == (
        0.01,
        0.01,
        20000,
        10,
        100,
    )
    assert d.popsize is None
    assert d.start is ne.StartMode.RANDOM
    assert d.architectures == (True,)
    assert ne.NeuroevoConfig(compare=True).architectures == (True, False)


def test_fitness_is_minus_length_and_minus_1000_at_500() -> None:
    f = ne.fitness_of_steps(np.array([1, 9, 499, 500]))
    assert f.tolist() == [-1.0, -9.0, -499.0, -1000.0]
    assert all(v > ne.FTARGET for v in f[:3])
    assert f[3] <= ne.FTARGET
    assert [ne.steps_of_fitness(v) for v in f] == [1, 9, 499, 500]


def test_trial_seeds_do_not_depend_on_compare() -> None:
    one = ne.trial_specs(ne.NeuroevoConfig(trials=3, seed=9))
    both = ne.trial_specs(ne.NeuroevoConfig(trials=3, seed=9, compare=True))
    assert [s.seed for s in one] == [s.seed for s in both if s.bias]
    assert len({s.seed for s in both}) == 6


@pytest.fixture(scope="module")
def nobias_trials():
    config = ne.NeuroevoConfig(bias=False, trials=3, seed=11, test_episodes=30)
    return [ne.run_trial(s) for s in ne.trial_specs(config)]


def test_trial_is_deterministic(nobias_trials) -> None:
    spec = ne.trial_specs(ne.NeuroevoConfig(bias=False, trials=3, seed=11, test_episodes=30))[0]
    again = ne.run_trial(spec)
    assert again == nobias_trials[0]
    assert from_json(ne.TrialResult, to_json(nobias_trials[0])) == nobias_trials[0]
    assert spec.key == again.key == "nobias-1"
    assert again.policy_file == "policies/nobias-1.json"


def test_trial_records_are_consistent(nobias_trials) -> None:
    for t in nobias_trials:
        assert t.solved
        assert t.stop_reason == "solved"
        assert t.best_steps == 500
        assert len(t.train_episodes) == t.evaluations == t.history[-1][1]
        assert t.generations == len(t.history)
        # only the last episode reached 500 steps: the trial stops at the first one
        assert [s for _, s in t.train_episodes].count(500) == 1
        assert t.train_episodes[-1] == (t.solved_on_reset_seed, 500)
        train = {s for s, _ in t.train_episodes}
        test = {s for s, _ in t.test_episodes}
        assert not train & test
        assert all(s % 2 == 0 for s in train)
        assert all(s % 2 == 1 for s in test)
        assert len(t.test_episodes) == 30
        # a bias-free network is odd: from the mirrored start -s it lasts exactly as long
        assert t.mirror_agreement == 1.0
        assert list(t.test_mirror_steps) == [s for _, s in t.test_episodes]
        assert t.held_out.mean == pytest.approx(np.mean([s for _, s in t.test_episodes]))
        # history: best so far is monotone and ends at 500
        so_far = [h[3] for h in t.history]
        assert so_far == sorted(so_far)
        assert so_far[-1] == 500


def test_solution_replays_in_plain_gymnasium(nobias_trials) -> None:
    for t in nobias_trials:
        assert replay_in_gymnasium(t.vector, t.bias, t.solved_on_reset_seed) == 500
        # and the recorded test lengths are gymnasium's too
        for seed, steps in t.test_episodes[:5]:
            assert replay_in_gymnasium(t.vector, t.bias, seed) == steps


@pytest.fixture(scope="module")
def bias_trial():
    """A with-bias trial that solves quickly (seed 20: at evaluation 83)."""
    config = ne.NeuroevoConfig(bias=True, trials=1, seed=20, budget=500, test_episodes=10)
    return ne.run_trial(ne.trial_specs(config)[0])


@pytest.mark.slow
def test_with_bias_solution_replays_in_plain_gymnasium(bias_trial) -> None:
    t = bias_trial
    assert t.bias
    assert t.solved
    assert len(t.vector) == 31
    assert t.evaluations < 500
    assert t.train_episodes[-1] == (t.solved_on_reset_seed, 500)
    assert replay_in_gymnasium(t.vector, True, t.solved_on_reset_seed) == 500
    for seed, steps in t.test_episodes:
        assert replay_in_gymnasium(t.vector, True, seed) == steps
    # the mirrored lengths are those of the torch policy from the reflected start
    for (seed, _), mirrored in list(zip(t.test_episodes, t.test_mirror_steps, strict=True))[:3]:
        assert gymnasium_episode(t.vector, True, seed, mirrored=True).steps == mirrored


def test_trial_leaves_numpys_global_random_state_alone() -> None:
    spec = ne.trial_specs(ne.NeuroevoConfig(trials=1, seed=3, budget=60, test_episodes=2))[0]
    np.random.seed(2024)
    before = np.random.get_state()
    first = ne.run_trial(spec)
    after = np.random.get_state()
    assert np.array_equal(before[1], after[1])
    assert before[2:] == after[2:]
    np.random.seed(7)  # another global state: the same trial
    again = ne.run_trial(spec)
    assert first.train_episodes == again.train_episodes
    assert first.vector == again.vector


@pytest.mark.slow
def test_trial_runs_without_torch() -> None:
    """Workers run run_trial: it must not pay for importing torch (~1 s per process)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from orlcli.experiments import neuroevo as ne\n"
        "spec = ne.trial_specs(ne.NeuroevoConfig(bias=False, trials=1, seed=1, budget=50,"
        " test_episodes=2))[0]\n"
        "r = ne.run_trial(spec)\n"
        "ne.summarise_architecture(False, [r])\n"
        "print(r.evaluations, 'torch' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    evaluations, torch_loaded = done.stdout.split()
    assert int(evaluations) >= 1
    assert torch_loaded == "False"


@pytest.mark.slow  # a memory bound over 8000 episodes
def test_balance_steps_does_not_copy_the_vector_per_episode() -> None:
    import tracemalloc

    vector = np.array(
        ne.run_trial(ne.trial_specs(ne.NeuroevoConfig(bias=False, trials=1, seed=1))[0]).vector
    )
    seeds = list(range(1, 16001, 2))
    expected = cartpole.rollout_mlp(
        np.tile(vector, (len(seeds), 1)), False, cartpole.reset_states(seeds)
    )
    tracemalloc.start()
    got = ne.balance_steps(vector, False, seeds)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert got.tolist() == expected.tolist()
    # one copy per episode would be 8000 x 25 x 8 bytes = 1.6 MB on top of the starts
    assert peak < len(seeds) * 25 * 8 / 2


def test_budget_and_pycma_stops_are_not_solved() -> None:
    spec = ne.trial_specs(ne.NeuroevoConfig(trials=1, seed=3, budget=20, test_episodes=2))[0]
    r = ne.run_trial(spec)
    assert not r.solved
    assert r.stop_reason == "budget"
    assert r.evaluations == 20
    assert r.solved_on_reset_seed is None
    assert len(r.train_episodes) == 20
    # a tiny step size in fixed-start mode: every candidate balances equally long -> pycma stops
    flat = ne.NeuroevoConfig(
        trials=1, seed=3, sigma0=1e-9, popsize=4, start="fixed", test_episodes=2
    )
    r = ne.run_trial(ne.trial_specs(flat)[0])
    assert not r.solved
    assert r.stop_reason.startswith("pycma:")
    assert "tolfun" in r.stop_reason
    assert len({s for s, _ in r.train_episodes}) == 1  # one reset seed for every evaluation


def test_fixed_start_uses_one_seed() -> None:
    spec = ne.trial_specs(ne.NeuroevoConfig(bias=False, trials=1, seed=4, start="fixed"))[0]
    r = ne.run_trial(spec)
    assert len({s for s, _ in r.train_episodes}) == 1


def test_median_ci_is_the_order_statistic_interval() -> None:
    x = [5, 1, 9, 3, 7, 2, 8, 4, 6, 10]
    iv = median_ci(x)
    # n = 10: P(Bin(10, 1/2) <= 1) = 0.0107 <= 0.025 < P(<= 2): ranks 2 and 9
    assert (iv.estimate, iv.low, iv.high) == (5.5, 2.0, 9.0)
    assert median_ci([1, 2, 3]).low is None  # too few values for 95%


def test_mean_ci_is_student_t() -> None:
    x = np.array([3.0, 5.0, 4.0, 8.0])
    iv = mean_ci(x)
    lo, hi = stats.t.interval(0.95, 3, loc=x.mean(), scale=stats.sem(x))
    assert iv.estimate == 5.0
    assert iv.low == pytest.approx(lo)
    assert iv.high == pytest.approx(hi)


def test_summary_and_comparison(nobias_trials) -> None:
    spec = ne.trial_specs(ne.NeuroevoConfig(trials=1, seed=3, budget=20, test_episodes=2))[0]
    unsolved = ne.run_trial(spec)
    s = ne.summarise_architecture(False, nobias_trials)
    assert s.parameters == 25
    assert s.solved == 3
    assert s.stop_reasons == {"solved": 3}
    assert s.evaluations_median.estimate == float(np.median([t.evaluations for t in nobias_trials]))
    c = ne.compare([unsolved], nobias_trials)
    expected = stats.mannwhitneyu([math.inf], [t.evaluations for t in nobias_trials])
    assert c.evaluations.u_bias == expected.statistic
    assert c.evaluations.p_value == pytest.approx(expected.pvalue)
    assert c.test_steps.p_value is None  # no solution with bias to test
    assert "Evaluations to solve" in c.reading
    assert "not testable" in c.reading
    assert s.evaluations_mean.n == s.evaluations_median.n == s.test_mean_steps.n == 3
    assert "over the 3 solved trials" in s.note
    assert "null" not in s.note
    # no trial solved: the statistics are null, and the summary says why
    none = ne.summarise_architecture(True, [unsolved])
    assert none.solved == 0
    assert none.evaluations_median.estimate is None
    assert none.evaluations_median.n == 0
    assert none.test_mean_steps.n == 0
    assert "no trial solved" in none.note
    assert "null" in none.note


def test_retest_policy(nobias_trials) -> None:
    t = nobias_trials[0]
    config = ne.RetestConfig(file="x.json", test_episodes=20, seed=5)
    e = ne.retest_policy(config, np.array(t.vector), False, t.solved_on_reset_seed)
    assert e.replay_steps == 500
    assert len(e.episodes) == 20
    assert all(s % 2 == 1 for s, _ in e.episodes)
    lengths = cartpole.rollout_mlp(
        np.repeat(np.array([t.vector]), 20, axis=0),
        False,
        cartpole.reset_states([s for s, _ in e.episodes]),
    )
    assert lengths.tolist() == [n for _, n in e.episodes]
    assert e.stats.frac_500 == pytest.approx(np.mean(lengths == 500))
    (table,) = e.tables()
    assert table.file == "test_episodes.csv"
    assert table.header == ("episode", "reset_seed", "steps")
    assert [r[0] for r in table.rows()] == list(range(1, 21))
    assert e.results()["test"] == to_json(e.stats)
    assert e.results()["file"] == "x.json"
    with pytest.raises(ConfigError) as info:
        ne.RetestConfig(test_episodes=0)
    assert info.value.field == "test_episodes"


@pytest.fixture(scope="module")
def compare_result():
    """seed 4: bias-1 solves, bias-2 runs out of budget, both bias-free trials solve."""
    config = ne.NeuroevoConfig(compare=True, trials=2, seed=4, budget=300, test_episodes=10)
    return ne.run_neuroevo(config)


def test_tables_have_the_documented_columns(compare_result) -> None:
    tables = {t.file: t for t in compare_result.tables()}
    assert list(tables) == [
        "trials.csv",
        "generations.csv",
        "train_episodes.csv",
        "test_episodes.csv",
    ]
    assert tables["trials.csv"].header == (
        *("architecture", "bias", "trial", "seed", "solved", "evaluations", "generations"),
        *("popsize", "stop_reason", "best_steps", "solved_on_reset_seed", "test_episodes"),
        *("test_mean_steps", "test_std_steps", "test_median_steps", "test_min_steps"),
        *("test_max_steps", "test_frac_500", "test_mirror_agreement", "policy_file"),
    )
    assert tables["generations.csv"].header == (
        *("architecture", "trial", "generation", "evaluations", "best_steps"),
        *("best_steps_so_far", "sigma"),
    )
    assert tables["train_episodes.csv"].header == (
        *("architecture", "trial", "evaluation", "generation", "candidate", "reset_seed", "steps"),
    )
    assert tables["test_episodes.csv"].header == (
        *("architecture", "trial", "episode", "reset_seed", "steps", "mirror_steps"),
    )
    trials = compare_result.trials
    assert [r.policy_file for r in tables["trials.csv"].records] == [t.policy_file for t in trials]
    for t, row in zip(trials, tables["trials.csv"].records, strict=True):
        assert (row.test_mean_steps, row.test_episodes) == (t.held_out.mean, 10)
        assert row.test_mirror_agreement == t.mirror_agreement
    # every training episode sits in the generation whose cumulative count covers it
    for t in trials:
        rows = [r for r in tables["train_episodes.csv"].records if r.architecture == t.architecture]
        rows = [r for r in rows if r.trial == t.trial]
        assert [r.evaluation for r in rows] == list(range(1, t.evaluations + 1))
        bounds = {h[0]: h[1] for h in t.history}
        assert all(r.evaluation <= bounds[r.generation] for r in rows)
        assert all(r.candidate == r.evaluation - bounds.get(r.generation - 1, 0) for r in rows)
    assert len(tables["test_episodes.csv"].records) == 10 * len(trials)


def test_documents_are_the_policy_files(compare_result) -> None:
    from orlcli.policies.layout import parse_policy_document

    documents = compare_result.documents()
    assert [path for path, _ in documents] == [t.policy_file for t in compare_result.trials]
    for (_, doc), t in zip(documents, compare_result.trials, strict=True):
        vector, bias, seed = parse_policy_document(doc)
        assert vector.tolist() == list(t.vector)
        assert bias is t.bias
        assert seed == t.solved_on_reset_seed


def test_results_block(compare_result) -> None:
    results = compare_result.results()
    assert [(t["bias"], t["trial"]) for t in results["trials"]] == [
        (True, 1),
        (True, 2),
        (False, 1),
        (False, 2),
    ]
    assert set(results["by_architecture"]) == {"bias", "nobias"}
    assert results["by_architecture"]["nobias"]["evaluations_median"]["method"] == (
        "order statistics"
    )
    reading = results["comparison"]["reading"]
    assert reading.startswith("Evaluations to solve: median with unsolved trials ranked last, ")
    assert "median over the solutions of each one's mean test length, " in reading
    assert results["comparison"]["test_steps"]["quantity"] == "mean test steps"


def test_a_trial_log_is_reused(compare_result, tmp_path) -> None:
    """Trials finished in the log are decoded, not run again; the result is the same."""
    from orlcli.output.trial_log import TrialLog

    config = compare_result.config
    header = TrialLog.header_of("neuroevo", config.seed, {})
    log = TrialLog.start(tmp_path, header)
    first = compare_result.trials[0]
    log.append(first.key, to_json(first), 123.0)
    resumed = TrialLog.resume(tmp_path, header)
    again = ne.run_neuroevo(config, workers=1, log=resumed)
    assert again.trials == compare_result.trials
    # a trial's time is the log's, beside its result: the logged one is kept, the others measured
    seconds = resumed.seconds()
    assert list(seconds) == [t.key for t in compare_result.trials]
    assert seconds[first.key] == 123.0


def test_docs_from_python_snippet_runs(tmp_path, monkeypatch, capsys) -> None:
    from pathlib import Path

    page = (Path(__file__).resolve().parents[2] / "docs" / "neuroevo.md").read_text()
    section = page.split("## From Python", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    assert len([line for line in code.splitlines() if line.strip()]) == 3  # three lines
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/neuroevo.md", "exec"), {})
    assert "Mann-Whitney" in capsys.readouterr().out
    from orlcli.experiments.neuroevo import NeuroevoConfig, run_neuroevo
    from orlcli.output.writers import write_result

    result = run_neuroevo(NeuroevoConfig(bias=False, trials=1, budget=50, test_episodes=2, seed=1))
    write_result(tmp_path / "out", result)
    written = sorted(
        p.relative_to(tmp_path / "out").as_posix() for p in (tmp_path / "out").rglob("*.*")
    )
    assert written == sorted([*(t.file for t in result.tables()), "policies/nobias-1.json"])

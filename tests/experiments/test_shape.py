"""The ``orl shape`` engine: config validation, results, tables, the learning sweep, resume."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from orlcli.envs.riverswim import riverswim_model
from orlcli.errors import ConfigError
from orlcli.experiments.shape import (
    LearningRun,
    ShapeConfig,
    check_workers,
    checkpoint_steps,
    learning_settings,
    learning_trials,
    load_problem,
    run_learning_trial,
    run_shape,
)
from orlcli.mdp.finite import policy_iteration
from orlcli.output.trial_log import TrialLog
from orlcli.output.writers import csv_text
from orlcli.records import from_json, to_json

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"states": 1}, "states"),
        ({"states": 4, "mdp": "x.json"}, "states"),
        ({"gamma": 1.0}, "gamma"),
        ({"gamma": 0.0}, "gamma"),
        ({"index_base": 2}, "index_base"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"runs": 0}, "runs"),
        ({"steps": 0}, "steps"),
        ({"epsilon": 1.5}, "epsilon"),
        ({"step_exponent": 0.5}, "step_exponent"),
        ({"phi": "s.real"}, "phi"),
        ({"phi": "__import__('os')"}, "phi"),
    ],
)
def test_config_refuses_bad_fields(fields: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        ShapeConfig(**fields)
    assert info.value.field == field


def test_an_mdp_file_is_read_by_the_caller_and_recorded_by_its_path(tmp_path) -> None:
    from orlcli.inputs import load_mdp
    from orlcli.records import to_json

    path = tmp_path / "m.json"
    path.write_text('{"P": [[[0.5, 0.5]], [[0.0, 1.0]]], "R": [[1.0], [0.0]]}')
    with pytest.raises(ConfigError) as info:  # the engine opens no file
        load_problem(ShapeConfig(mdp=path))
    assert info.value.field == "mdp"
    config = ShapeConfig(mdp=path, model=load_mdp(path), phi="0")
    assert run_shape(config).problem.source == str(path)
    assert to_json(config)["mdp"] == str(path)
    assert "model" not in to_json(config)
    with pytest.raises(ConfigError):  # a model says which file it came from
        ShapeConfig(model=load_mdp(path))


@pytest.mark.parametrize("workers", [0, 257])
def test_workers_outside_1_to_256_are_refused(workers: int) -> None:
    with pytest.raises(ConfigError) as info:
        check_workers(workers)
    assert info.value.field == "workers"
    with pytest.raises(ConfigError):
        run_shape(ShapeConfig(), workers=workers)


def test_defaults_are_the_assignment_case() -> None:
    config = ShapeConfig()
    problem = load_problem(config)
    assert problem.n_states == 6
    assert problem.gamma == 0.98
    assert problem.index_base == 1
    np.testing.assert_array_equal(problem.phi, np.arange(1, 7) / 2)
    assert problem.state_numbers == [1, 2, 3, 4, 5, 6]


def test_results_block() -> None:
    result = run_shape(ShapeConfig(states=6, phi="s/2"))
    block = result.results()
    assert block["states"] == [1, 2, 3, 4, 5, 6]
    assert block["index_base"] == 1
    assert block["phi"] == [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    assert len(block["reward"]) == 6
    assert all(len(row) == 2 for row in block["shaped_reward"])
    assert block["shaped_reward"][0] == pytest.approx([0.04, 0.186])
    assert block["shaped_reward"][5] == pytest.approx([-0.55, 0.744])
    assert block["optimal_policy"] == ["right"] * 6 == block["shaped_optimal_policy"]
    assert block["policy_invariant"] is True
    assert block["value_identity_max_error"] < 1e-12
    assert block["identities_hold"] is True
    assert result.identities_hold
    assert block["vstar_potential_zero_value"] is None
    assert "learning" not in block
    np.testing.assert_allclose(
        np.array(block["shaped_v_star"]),
        np.array(block["v_star"]) - np.arange(1, 7) / 2,
        atol=1e-12,
    )


def test_index_base_zero_shifts_by_one_minus_gamma_over_two() -> None:
    one = run_shape(ShapeConfig(phi="s/2"))
    zero = run_shape(ShapeConfig(phi="s/2", index_base=0))
    np.testing.assert_allclose(zero.shaped_reward - one.shaped_reward, (1 - 0.98) / 2, atol=1e-12)
    assert zero.results()["states"] == [0, 1, 2, 3, 4, 5]


def test_vstar_potential() -> None:
    result = run_shape(ShapeConfig(phi="vstar"))
    P, R = riverswim_model(6)
    q, _, _ = policy_iteration(P, R, 0.98)
    np.testing.assert_allclose(result.problem.phi, q.max(axis=1), atol=1e-12)
    assert result.vstar_zero is True
    assert result.identities_hold
    assert result.check.shaped_value_max_abs < 1e-12


def test_learning_settings_do_not_repeat() -> None:
    vstar = np.ones(6)
    for phi, names in [
        ("s/2", ["Phi = 0", "Phi = s/2", "Phi = V*"]),
        ("0", ["Phi = 0", "Phi = V*"]),
        ("vstar", ["Phi = 0", "Phi = V*"]),
    ]:
        config = ShapeConfig(phi=phi)
        got = [name for name, _ in learning_settings(config, load_problem(config), vstar)]
        assert got == names


def test_checkpoints() -> None:
    steps = checkpoint_steps(300_000)
    assert steps[0] == 1
    assert steps[-1] == 300_000
    assert np.all(np.diff(steps) > 0)
    assert checkpoint_steps(1).tolist() == [1]


def _learn(workers: int = 1, **kwargs):
    config = ShapeConfig(learn=True, runs=4, steps=3000, **kwargs)
    return run_shape(config, workers=workers).results()


def test_learning_is_deterministic_under_a_seed() -> None:
    first = _learn(seed=7)
    assert first == _learn(seed=7)
    assert first["learning"] != _learn(seed=8)["learning"]


@pytest.mark.slow
def test_learning_block_and_shaping_helps_on_riverswim() -> None:
    block = _learn(seed=3)["learning"]
    names = [s["name"] for s in block["settings"]]
    assert names == ["Phi = 0", "Phi = s/2", "Phi = V*"]
    by_name = {s["name"]: s for s in block["settings"]}
    for setting in block["settings"]:
        assert setting["runs"] == 4
        assert len(setting["policy_diff_mean"]) == len(block["checkpoints"])
        for settled, first in zip(
            setting["settled_steps"], setting["first_optimal_steps"], strict=True
        ):
            assert settled is None or (first is not None and first <= settled <= 3000)
    # unshaped epsilon-greedy Q-learning stays on the left bank (the 0.05 reward) here;
    # both potentials lead every run to the optimal "always right" policy
    assert by_name["Phi = 0"]["settled_runs"] == 0
    assert by_name["Phi = V*"]["settled_runs"] == 4
    assert by_name["Phi = s/2"]["settled_runs"] >= 3
    assert by_name["Phi = V*"]["final_v_error_mean"] < by_name["Phi = 0"]["final_v_error_mean"]


@pytest.mark.slow
def test_workers_do_not_change_results() -> None:
    assert _learn(seed=5, workers=2) == _learn(seed=5, workers=1)


def test_learning_mask_uses_the_optimal_sets_of_m_at_any_potential() -> None:
    # Phi = 1e7 s once widened M's optimal sets (left "optimal" at state 1), so Q-learning's
    # PolicyDiff did not count left there. Q starts at 0 (greedy = left everywhere) and one
    # step cannot make right greedy at 5 of the states: PolicyDiff(1) is at least 5 of 6
    # wrong, and all 6 with the mask of M alone (state 1 is the only one updated). At the
    # default tolerance 1e-8 this Phi is refused (see below); 1e-5 makes it verifiable
    config = ShapeConfig(phi="1e7*s", tolerance=1e-5, learn=True, runs=1, steps=1)
    result = run_shape(config)
    assert result.check.optimal_actions == [frozenset({1})] * 6
    for setting in result.learning.settings:
        assert setting.policy_diff_mean[0] >= 5
    zero = result.learning.settings[0]
    assert zero.name == "Phi = 0"
    assert zero.policy_diff_mean.tolist() == [6.0]


def test_results_state_the_tolerance_rule() -> None:
    block = run_shape(ShapeConfig(phi="1e7*s", tolerance=1e-5)).results()
    assert block["optimal_actions"] == [["right"]] * 6
    # M's tolerance stays at M's scale (1e-5 * max|Q*_M|), not Phi's (1e-5 * 6e7 = 600)
    assert block["optimal_actions_tolerance"] < 1e-3
    assert block["tolerance"] == pytest.approx(
        block["optimal_actions_tolerance"] + block["rounding_allowance"]
    )
    assert "max(1, max|Q*_M|)" in block["tolerance_rule"]


@pytest.mark.parametrize(
    ("fields", "fragment"),
    [
        ({"phi": "1e307*s"}, "max|Phi| = 6e+307"),  # once "verified" with a tolerance of 4e295
        ({"phi": "1e7*s"}, "max|Phi| = 6e+07"),
        ({"phi": "vstar", "gamma": 0.9999999}, "--tolerance 1e-08"),
    ],
)
def test_potentials_float64_cannot_verify_are_refused(fields: dict, fragment: str) -> None:
    config = ShapeConfig(**fields)
    with pytest.raises(ConfigError) as info:
        load_problem(config)
    message = info.value.message()
    assert info.value.field == "phi"
    assert message.startswith("--phi accepts a potential small")
    assert "float64" in message
    assert "rounding" in message
    assert fragment in message
    assert "\n" not in message
    with pytest.raises(ConfigError):
        run_shape(config)


def test_the_largest_verifiable_potential_is_accepted() -> None:
    # max|Phi| = 6c with c just inside the limit the refusal names (3.4e5 on RiverSwim 6)
    with pytest.raises(ConfigError, match=r"use max\|Phi\| <= ([0-9.e+]+)") as info:
        load_problem(ShapeConfig(phi="1e6*s"))
    limit = float(re.search(r"<= ([0-9.e+]+)", info.value.message()).group(1))
    result = run_shape(ShapeConfig(phi=f"{0.99 * limit / 6:.6g}*s"))
    assert result.identities_hold
    assert result.check.policy_invariant


def test_learning_bands_stay_in_the_range_of_the_metric() -> None:
    # two runs give a wide t-band (t_{0.975,1} = 12.7): unclipped it leaves [0, S]
    learning = run_shape(ShapeConfig(states=4, learn=True, runs=2, steps=400, seed=5)).learning
    for setting in learning.settings:
        low, high = setting.policy_diff_band
        assert np.all(low >= 0.0)
        assert np.all(high <= 4.0)
        assert np.all(low <= setting.policy_diff_mean + 1e-12)
        assert np.all(high >= setting.policy_diff_mean - 1e-12)
        assert np.all(setting.v_error_band[0] >= 0.0)
    assert "clipped" in learning.band


def _csvs(result) -> dict[str, str]:
    return {table.file: csv_text(table) for table in result.tables()}


def test_tables_have_the_columns_of_the_files() -> None:
    result = run_shape(ShapeConfig(learn=True, runs=2, steps=300, seed=1))
    headers = {table.file: list(table.header) for table in result.tables()}
    assert headers == {
        # the five required columns first, in this order; then the numbering of "state"
        "rewards.csv": ["state", "action", "reward", "shaped_reward", "phi", "index_base"],
        "values.csv": [
            "state",
            "phi",
            "v_star",
            "shaped_v_star",
            "v_star_minus_phi",
            "optimal_actions",
            "shaped_optimal_actions",
            "index_base",
        ],
        "learning_curves.csv": [
            "setting",
            "step",
            "policy_diff_mean",
            "policy_diff_lo",
            "policy_diff_hi",
            "v_error_mean",
            "v_error_lo",
            "v_error_hi",
            "q_error_mean",
        ],
        "learning_runs.csv": [
            "setting",
            "run",
            "first_optimal_step",
            "settled_step",
            "final_policy_diff",
            "final_v_error",
        ],
    }
    rows = {table.file: list(table.rows()) for table in result.tables()}
    assert rows["rewards.csv"][0] == (1, "left", 0.05, pytest.approx(0.04), 0.5, 1)
    assert rows["values.csv"][0][5:] == ("right", "right", 1)
    assert len(rows["learning_curves.csv"]) == 3 * len(result.learning.checkpoints)
    assert [r[:2] for r in rows["learning_runs.csv"]][:2] == [("Phi = 0", 0), ("Phi = 0", 1)]
    plain = run_shape(ShapeConfig())
    assert [t.file for t in plain.tables()] == ["rewards.csv", "values.csv"]


def test_identities_are_the_verdict() -> None:
    result = run_shape(ShapeConfig(phi="vstar"))
    claims = [i.claim for i in result.identities()]
    assert claims == [
        "optimal policies of M and M' coincide",
        "V*_M' = V*_M - Phi",
        "Phi = V*_M gives V*_M' = 0",
    ]
    assert all(i.holds for i in result.identities())
    assert result.identities_hold
    assert len(run_shape(ShapeConfig()).identities()) == 2


def test_a_learning_run_round_trips_through_the_trial_log_exactly() -> None:
    config = ShapeConfig(learn=True, runs=2, steps=500, seed=4)
    problem = load_problem(config)
    check = run_shape(config, problem=problem).check
    trial = learning_trials(config, problem, check)[1]
    assert trial.key == "run-1"
    run = run_learning_trial(trial)
    assert isinstance(run, LearningRun)
    assert run.run == 1
    assert len(run.traces) == 3
    back = from_json(LearningRun, json.loads(json.dumps(to_json(run))))
    assert back == run


def test_resume_after_a_partial_log_gives_identical_tables(tmp_path: Path, monkeypatch) -> None:
    import orlcli.experiments.shape as engine

    config = ShapeConfig(learn=True, runs=4, steps=1500, seed=21)
    header = TrialLog.header_of("shape", config.seed, {"runs": 4})
    full = run_shape(config, log=TrialLog.start(tmp_path / "full", header))
    lines = (tmp_path / "full" / "trials.jsonl").read_text().splitlines()
    assert len(lines) == 1 + 4
    partial = tmp_path / "partial"
    partial.mkdir()
    (partial / "trials.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:40])  # torn
    ran = []

    def counting(trial):
        ran.append(trial.run)
        return run_learning_trial(trial)

    monkeypatch.setattr(engine, "run_learning_trial", counting)
    resumed = run_shape(config, log=TrialLog.resume(partial, header))
    assert ran == [2, 3]
    assert _csvs(resumed) == _csvs(full)
    assert resumed.results() == full.results()


def test_write_result_gives_the_csvs_without_the_cli(tmp_path: Path) -> None:
    from orlcli.output.writers import write_result

    result = run_shape(ShapeConfig(learn=True, runs=2, steps=300, seed=2))
    write_result(tmp_path / "out", result)
    for file, text in _csvs(result).items():
        assert (tmp_path / "out" / file).read_text() == text


def test_the_from_python_snippet_of_the_docs_runs(tmp_path: Path, monkeypatch, capsys) -> None:
    page = (ROOT / "docs" / "shape.md").read_text()
    section = page.split("## From Python", 1)[1]
    section = section.split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len([line for line in blocks[0].splitlines() if line]) == 3  # the run in three lines
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/shape.md", "exec"), namespace)
    assert capsys.readouterr().out.strip() == "True"
    assert (tmp_path / "shape-out" / "learning_runs.csv").is_file()


@pytest.mark.slow
def test_a_run_on_dask_equals_a_local_run(dask_scheduler: str) -> None:
    config = ShapeConfig(learn=True, runs=3, steps=1000, seed=13)
    local = run_shape(config, workers=1)
    remote = run_shape(config, dask_address=dask_scheduler)
    assert remote.results() == local.results()
    assert _csvs(remote) == _csvs(local)

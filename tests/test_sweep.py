"""The sweep runner: results in spec order, logged as they finish, resumed from the log."""

from __future__ import annotations

import json

import pytest
from orltest import Square as Outcome
from orltest import SquareSpec as Spec
from orltest import square

from orlcli.output.trial_log import TrialLog, read_log
from orlcli.records import to_json
from orlcli.sweep import run_sweep


def test_results_come_back_in_spec_order_for_any_worker_count() -> None:
    specs = [Spec(i) for i in range(5)]
    serial = run_sweep(square, specs, Outcome, workers=1)
    parallel = run_sweep(square, specs, Outcome, workers=2)
    assert serial == parallel == [Outcome(i, i * i) for i in range(5)]


def test_every_result_is_logged_and_a_resume_runs_only_the_rest(tmp_path) -> None:
    header = TrialLog.header_of("demo", 1, {"n": 5})
    log = TrialLog.start(tmp_path, header)
    specs = [Spec(i) for i in range(5)]
    run_sweep(square, specs[:3], Outcome, log=log)
    _, done = read_log(log.path)
    assert done == {f"t-{i}": to_json(Outcome(i, i * i)) for i in range(3)}

    ran = []

    def counting(spec: Spec) -> Outcome:
        ran.append(spec.index)
        return square(spec)

    resumed = TrialLog.resume(tmp_path, header)
    results = run_sweep(counting, specs, Outcome, log=resumed)
    assert ran == [3, 4]
    assert results == [Outcome(i, i * i) for i in range(5)]


def test_a_damaged_log_entry_is_run_again(tmp_path) -> None:
    header = TrialLog.header_of("demo", 1, {})
    log = TrialLog.start(tmp_path, header)
    log.append("t-0", {"index": 0})  # the square is missing
    ran = []

    def counting(spec: Spec) -> Outcome:
        ran.append(spec.index)
        return square(spec)

    run_sweep(counting, [Spec(0)], Outcome, log=TrialLog.resume(tmp_path, header))
    assert ran == [0]


def test_duplicate_keys_are_refused() -> None:
    with pytest.raises(ValueError, match="trial keys must be unique"):
        run_sweep(square, [Spec(1), Spec(1)], Outcome)


def test_each_trial_is_timed_beside_its_result_not_in_it(tmp_path) -> None:
    header = TrialLog.header_of("demo", 1, {})
    log = TrialLog.start(tmp_path, header)
    run_sweep(square, [Spec(0), Spec(1)], Outcome, log=log)
    lines = [json.loads(x) for x in log.path.read_text().splitlines()[1:]]
    assert [set(x) for x in lines] == [{"kind", "key", "result", "wall_s"}] * 2
    assert [x["result"] for x in lines] == [to_json(Outcome(i, i * i)) for i in range(2)]
    times = {x["key"]: x["wall_s"] for x in lines}
    assert log.seconds() == times
    assert all(s >= 0 for s in times.values())
    assert TrialLog.resume(tmp_path, header).seconds() == times  # a resumed run keeps them

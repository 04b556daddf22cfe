"""The ask/tell trial loop: stop rules, evaluation counting, and the pycma wrapper."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from orlcli.algos.cmaes import CMAES, default_popsize
from orlcli.algos.search import Evaluation, run_search


class ScriptedOptimizer:
    """Hands out fixed populations; records what it was told."""

    name = "scripted"

    def __init__(self, populations, stop_after=None):
        self.populations = [np.asarray(p, dtype=float) for p in populations]
        self.told = []
        self.stop_after = stop_after

    @property
    def step_size(self) -> float:
        return 1.0

    def ask(self):
        return self.populations[len(self.told)]

    def tell(self, candidates, fitness, records=()):
        self.told.append(list(fitness))

    def stop(self):
        if self.stop_after is not None and len(self.told) >= self.stop_after:
            return {"tolfun": 1e-11}
        return {}


class SumEvaluator:
    """Fitness = -sum(x); solved when sum(x) >= 10; records (evaluations before, index)."""

    def __init__(self):
        self.calls = []
        self.seen = 0

    def evaluate(self, candidates):
        first_evaluation = self.seen
        self.seen += len(candidates)
        self.calls.append((first_evaluation, len(candidates)))
        s = candidates.sum(axis=1)
        return Evaluation(-s, s >= 10, [(first_evaluation, i) for i in range(len(candidates))])


def test_stops_at_first_solution_in_candidate_order() -> None:
    pops = [[[1], [2], [3]], [[4], [11], [12]]]
    opt, ev = ScriptedOptimizer(pops), SumEvaluator()
    r = run_search(opt, ev, budget=100)
    assert r.solved and r.stop_reason == "solved"
    assert r.evaluations == 3 + 2  # the 2nd candidate of generation 2
    assert r.generations == 2
    assert r.x_best.tolist() == [11.0]  # not the fitter 12, which comes later
    assert r.record_best == (3, 1)
    assert [g.evaluations for g in r.history] == [3, 5]
    assert [g.best_fitness for g in r.history] == [-3.0, -11.0]
    assert len(r.records) == 5
    assert len(opt.told) == 1  # the solving generation is not told
    assert ev.calls == [(0, 3), (3, 3)]


def test_budget_cuts_the_last_generation() -> None:
    pops = [[[1], [2], [3]]] * 5
    opt, ev = ScriptedOptimizer(pops), SumEvaluator()
    r = run_search(opt, ev, budget=7)
    assert not r.solved and r.stop_reason == "budget"
    assert r.evaluations == 7 and r.generations == 3
    assert ev.calls == [(0, 3), (3, 3), (6, 1)]
    assert len(opt.told) == 2
    assert r.x_best.tolist() == [3.0] and r.f_best == -3.0 and r.record_best == (0, 2)


def test_budget_exactly_filled_stops_without_another_ask() -> None:
    opt, ev = ScriptedOptimizer([[[1], [2]]] * 3), SumEvaluator()
    r = run_search(opt, ev, budget=4)
    assert r.evaluations == 4 and r.stop_reason == "budget" and r.generations == 2


def test_optimizer_stop_is_reported() -> None:
    opt, ev = ScriptedOptimizer([[[1], [2]]] * 9, stop_after=2), SumEvaluator()
    r = run_search(opt, ev, budget=1000)
    assert not r.solved and r.stop_reason == "scripted:tolfun" and r.evaluations == 4


def test_budget_must_be_positive() -> None:
    with pytest.raises(ValueError):
        run_search(ScriptedOptimizer([[[1]]]), SumEvaluator(), budget=0)


def test_default_popsize_is_pycmas() -> None:
    assert default_popsize(31) == 14 and default_popsize(25) == 13
    for n in (2, 6, 25, 31, 100):
        # CMAES without a popsize leaves pycma's own default in place
        assert default_popsize(n) == CMAES(np.zeros(n), 1.0, seed=1).popsize


def test_cmaes_is_seeded_and_writes_no_files(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)

    def asks(seed):
        es = CMAES(np.zeros(5), 0.5, seed=seed)
        out = []
        for _ in range(3):
            x = es.ask()
            out.append(x)
            es.tell(x, (x**2).sum(axis=1))
        return np.array(out)

    assert np.array_equal(asks(11), asks(11))
    assert not np.array_equal(asks(11), asks(12))
    assert os.listdir(tmp_path) == []  # no outcmaes/ or other pycma files
    assert CMAES(np.zeros(25), 0.01, seed=1).popsize == 13


def test_cmaes_solves_a_sphere_through_the_loop() -> None:
    class Sphere:
        def evaluate(self, candidates):
            f = (candidates**2).sum(axis=1)
            return Evaluation(f, f < 1e-6, [None] * len(candidates))

    r = run_search(CMAES(np.ones(4), 0.5, seed=3), Sphere(), budget=20000)
    assert r.solved and r.f_best < 1e-6 and r.evaluations < 20000


def _populations(es: CMAES, generations: int) -> list[np.ndarray]:
    out = []
    for _ in range(generations):
        x = es.ask()
        out.append(x)
        es.tell(x, (x**2).sum(axis=1))
    return out


def test_interleaved_instances_draw_what_each_draws_alone() -> None:
    """Each CMAES has its own generator: creating or stepping another one changes nothing."""
    alone_a = _populations(CMAES(np.zeros(6), 0.3, seed=5), 4)
    alone_b = _populations(CMAES(np.ones(6), 0.7, seed=6), 4)
    a = CMAES(np.zeros(6), 0.3, seed=5)
    b = CMAES(np.ones(6), 0.7, seed=6)  # created after a, before a's first ask
    got_a, got_b = [], []
    for _ in range(4):
        got_a += _populations(a, 1)
        got_b += _populations(b, 1)
    for x, y in zip(got_a + got_b, alone_a + alone_b, strict=True):
        assert np.array_equal(x, y)


def test_cmaes_never_touches_numpys_global_state() -> None:
    np.random.seed(12345)
    before = np.random.get_state()
    pops = _populations(CMAES(np.zeros(5), 0.5, seed=11), 5)
    after = np.random.get_state()
    assert before[0] == after[0] and np.array_equal(before[1], after[1])
    assert before[2:] == after[2:]
    # and the global state does not leak in: another global seed, the same populations
    np.random.seed(999)
    again = _populations(CMAES(np.zeros(5), 0.5, seed=11), 5)
    assert all(np.array_equal(x, y) for x, y in zip(pops, again, strict=True))


def test_cmaes_accepts_a_seed_sequence() -> None:
    seq = np.random.SeedSequence(77)
    a = _populations(CMAES(np.zeros(4), 0.5, seed=seq), 2)
    b = _populations(CMAES(np.zeros(4), 0.5, seed=np.random.SeedSequence(77)), 2)
    c = _populations(CMAES(np.zeros(4), 0.5, seed=77), 2)  # an int seeds the same sequence
    for x, y, z in zip(a, b, c, strict=True):
        assert np.array_equal(x, y) and np.array_equal(x, z)

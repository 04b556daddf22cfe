"""``orl shape`` engine: shape an MDP's reward with a potential, verify, optionally learn on it.

Steps (assignment part 3, SPEC.md "Potential-based reward shaping"):

1. the MDP: S-state RiverSwim (``orlcli.envs.riverswim``) or a JSON file
   (``orlcli.mdp.mdpfile``); the discount is ``gamma``;
2. the potential: an expression in s (numbered from ``index_base``) and n
   (``orlcli.mdp.potential``), or ``vstar`` for Phi = V*_M;
3. R' = R + gamma P Phi - Phi (``orlcli.mdp.shaping``), and the checks: the optimal
   policy sets coincide, V*_{M'} = V*_M - Phi, and V*_{M'} = 0 when Phi = V*_M;
4. with ``learn``: tabular Q-learning (``orlcli.algos.qlearning``) for Phi = 0, the
   given Phi and Phi = V*_M, ``runs`` runs of ``steps`` steps from state 1, every
   setting of run i on the same random stream. Curves of PolicyDiff(t) and
   ||V* - V_t||_inf (M's terms) with a 95% confidence band of the mean over runs, and
   per run the step from which the greedy policy stays optimal.

``load_problem`` reads and checks the inputs (raising ``ConfigError`` before any run
directory exists); ``run_shape`` computes; ``results_dict`` is summary.json's block.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from orlcli.errors import ConfigError
from orlcli.mdp.potential import VSTAR, parse_potential
from orlcli.mdp.shaping import (
    DEFAULT_TOLERANCE,
    ShapingCheck,
    shaped_reward,
    tolerance_rule,
    verify_shaping,
)

#: RiverSwim size when neither --states nor --mdp is given (the assignment's 6 states).
DEFAULT_STATES = 6
#: Learning-curve points per run (geometrically spaced steps, so early learning shows).
CHECKPOINTS = 120


@dataclass(frozen=True)
class ShapeConfig:
    """Options of ``orl shape``."""

    states: int | None = None  # RiverSwim states S (None: 6); not allowed together with mdp
    gamma: float = 0.98  # discount, strictly between 0 and 1
    mdp: Path | None = None  # JSON MDP file (P, R, optional names) instead of RiverSwim
    phi: str = "s/2"  # potential: an expression in s and n, or 'vstar' for Phi = V*_M
    index_base: int = 1  # number of the first state in s (1 as in the course, or 0)
    tolerance: float = DEFAULT_TOLERANCE  # relative tolerance of the identity checks
    learn: bool = False  # also run Q-learning on M and on the shaped MDPs
    runs: int = 20  # independent learning runs per setting (same seeds across settings)
    steps: int = 300_000  # steps per learning run (one continuing stream from state 1)
    epsilon: float = 0.15  # exploration probability of the epsilon-greedy learner
    step_exponent: float = 0.6  # omega in the step size alpha = 1 / N(s,a)^omega
    workers: int = 1  # processes for the learning runs (results do not depend on it)
    seed: int = 0  # run seed; learning run i uses child i of it

    def __post_init__(self) -> None:
        if self.states is not None and self.mdp is not None:
            raise ConfigError(
                "states", "no value together with --mdp (the file fixes S)", self.states
            )
        if self.states is not None and not 2 <= self.states <= 1000:
            raise ConfigError("states", "an integer from 2 to 1000", self.states)
        if not (isinstance(self.gamma, (int, float)) and 0.0 < self.gamma < 1.0):
            raise ConfigError("gamma", "a discount strictly between 0 and 1", self.gamma)
        if self.index_base not in (0, 1):
            raise ConfigError(
                "index_base", "1 (states 1..S, as in the course) or 0", self.index_base
            )
        if not (math.isfinite(self.tolerance) and 0.0 < self.tolerance <= 1e-3):
            raise ConfigError("tolerance", "a number in (0, 1e-3]", self.tolerance)
        if not 1 <= self.runs <= 10_000:
            raise ConfigError("runs", "an integer from 1 to 10000", self.runs)
        if not 1 <= self.steps <= 100_000_000:
            raise ConfigError("steps", "an integer from 1 to 1e8", self.steps)
        if not 0.0 <= self.epsilon <= 1.0:
            raise ConfigError("epsilon", "a probability in [0, 1]", self.epsilon)
        if not 0.5 < self.step_exponent <= 1.0:
            raise ConfigError(
                "step_exponent", "a number in (0.5, 1] (Robbins-Monro)", self.step_exponent
            )
        if not 1 <= self.workers <= 256:
            raise ConfigError("workers", "an integer from 1 to 256", self.workers)
        if not self.is_vstar:
            parse_potential(self.phi)  # refuses anything outside the grammar, runs nothing

    @property
    def is_vstar(self) -> bool:
        return self.phi.strip() == VSTAR


@dataclass(frozen=True)
class ShapeProblem:
    """The MDP and the potential values, checked: everything ``run_shape`` needs."""

    P: np.ndarray  # S x A x S
    R: np.ndarray  # S x A
    gamma: float
    phi: np.ndarray  # Phi per state
    source: str  # "riverswim" or the file path
    state_names: tuple[str, ...] | None  # from the file, if it names them
    action_names: tuple[str, ...]
    index_base: int

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def state_numbers(self) -> list[int]:
        return list(range(self.index_base, self.index_base + self.n_states))


def load_problem(config: ShapeConfig) -> ShapeProblem:
    """Build the MDP and evaluate Phi; every input problem is a ``ConfigError`` here."""
    if config.mdp is not None:
        from orlcli.mdp.mdpfile import load_mdp

        loaded = load_mdp(config.mdp)
        P, R = loaded.P, loaded.R
        source, state_names, action_names = str(config.mdp), loaded.state_names, loaded.action_names
    else:
        from orlcli.envs.riverswim import ACTION_NAMES, riverswim_model

        P, R = riverswim_model(config.states or DEFAULT_STATES)
        source, state_names, action_names = "riverswim", None, ACTION_NAMES
    if config.is_vstar:
        from orlcli.mdp.shaping import optimal_value

        phi = optimal_value(P, R, config.gamma)
    else:
        phi = parse_potential(config.phi).values(P.shape[0], config.index_base)
    return ShapeProblem(
        P, R, float(config.gamma), phi, source, state_names, tuple(action_names), config.index_base
    )


@dataclass(frozen=True)
class LearningSetting:
    """Q-learning with one potential, summarised over the runs."""

    name: str  # "Phi = 0", "Phi = s/2", "Phi = V*"
    phi: np.ndarray
    policy_diff_mean: np.ndarray  # per checkpoint
    policy_diff_band: tuple[np.ndarray, np.ndarray]  # 95% band of the mean, clipped to [0, S]
    v_error_mean: np.ndarray  # ||V* - V_t||_inf in M's terms, per checkpoint
    v_error_band: tuple[np.ndarray, np.ndarray]  # 95% band of the mean, clipped to >= 0
    q_error_mean: np.ndarray  # ||Q* - Q_t||_inf in M's terms, per checkpoint
    first_optimal_steps: list[int | None]  # per run: first t with an optimal greedy policy
    settled_steps: list[int | None]  # per run: t from which it stays optimal (None: not by the end)
    final_policy_diff: list[int]  # per run
    final_v_error: list[float]  # per run

    @property
    def settled_runs(self) -> int:
        return sum(s is not None for s in self.settled_steps)

    @property
    def median_settled_step(self) -> float | None:
        """Median over runs, an unsettled run counting as infinitely late (None if most are)."""
        return _median_step(self.settled_steps)

    @property
    def median_first_optimal_step(self) -> float | None:
        """Median first step with an optimal greedy policy (None: most runs never had one)."""
        return _median_step(self.first_optimal_steps)


def _median_step(steps: list[int | None]) -> float | None:
    values = sorted(math.inf if s is None else s for s in steps)
    n = len(values)
    median = values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2])
    return None if math.isinf(median) else float(median)


@dataclass(frozen=True)
class LearningResult:
    """The comparison of Q-learning with and without shaping."""

    checkpoints: np.ndarray  # steps t at which the curves are measured
    settings: list[LearningSetting]
    step_size: str  # the rule, in words
    band: str  # how the band is computed


@dataclass(frozen=True)
class ShapeResult:
    """R, R', the verification, and the learning comparison (if asked)."""

    config: ShapeConfig
    problem: ShapeProblem
    shaped_reward: np.ndarray  # R' (S x A)
    check: ShapingCheck
    learning: LearningResult | None

    @property
    def vstar_zero(self) -> bool | None:
        """For Phi = V*_M: is V*_{M'} = 0 within tolerance (None for other potentials)."""
        if not self.config.is_vstar:
            return None
        return self.check.shaped_value_max_abs <= self.check.tolerance

    @property
    def identities_hold(self) -> bool:
        return (
            self.check.policy_invariant
            and self.check.value_identity_holds
            and self.vstar_zero is not False
        )


def _learn_run(payload: dict[str, Any]) -> list[Any]:
    """One run of every setting on one random stream (module level: runs in worker processes)."""
    from orlcli.algos.qlearning import LearnerSpec, q_learning
    from orlcli.seeding import generator

    runs = q_learning(
        payload["P"],
        payload["R"],
        payload["gamma"],
        [LearnerSpec(phi) for phi in payload["phis"]],
        payload["steps"],
        payload["checkpoints"],
        generator(payload["seq"]),
        payload["qstar"],
        payload["optimal"],
        epsilon=payload["epsilon"],
        omega=payload["omega"],
        start_state=0,
    )
    return runs


def checkpoint_steps(steps: int, count: int = CHECKPOINTS) -> np.ndarray:
    """About ``count`` distinct, geometrically spaced steps from 1 to ``steps``."""
    return np.unique(np.round(np.geomspace(1, steps, count)).astype(np.int64))


def _band(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over runs (axis 0) and its 95% Student-t confidence band."""
    from orlcli.stats import t_band

    return t_band(values)


def learning_settings(
    config: ShapeConfig, problem: ShapeProblem, vstar: np.ndarray
) -> list[tuple[str, np.ndarray]]:
    """Phi = 0, the given Phi and Phi = V*, without repeating a potential."""
    settings = [("Phi = 0", np.zeros(problem.n_states))]
    if not config.is_vstar and np.any(problem.phi != 0.0):
        settings.append((f"Phi = {config.phi.strip()}", problem.phi))
    settings.append(("Phi = V*", vstar))
    return settings


def run_learning(
    config: ShapeConfig,
    problem: ShapeProblem,
    check: ShapingCheck,
    progress: Callable[[int], None] | None = None,
) -> LearningResult:
    """Q-learning for every setting over ``config.runs`` runs; same results for any workers."""
    from orlcli.parallel import run_tasks
    from orlcli.seeding import child_sequences

    settings = learning_settings(config, problem, check.v)
    optimal = np.zeros(check.q.shape, dtype=bool)
    for s, actions in enumerate(check.optimal_actions):
        optimal[s, sorted(actions)] = True
    checkpoints = checkpoint_steps(config.steps)
    payloads = [
        {
            "P": problem.P,
            "R": problem.R,
            "gamma": problem.gamma,
            "phis": [phi for _, phi in settings],
            "steps": config.steps,
            "checkpoints": checkpoints,
            "seq": seq,
            "qstar": check.q,
            "optimal": optimal,
            "epsilon": config.epsilon,
            "omega": config.step_exponent,
        }
        for seq in child_sequences(config.seed, config.runs)
    ]
    on_result = None if progress is None else (lambda i, r: progress(1))
    per_run = run_tasks(_learn_run, payloads, config.workers, on_result)
    out = []
    S = problem.n_states
    for k, (name, phi) in enumerate(settings):
        runs = [r[k] for r in per_run]
        pd_mean, pd_lo, pd_hi = _band(np.array([r.policy_diff for r in runs], dtype=float))
        ve_mean, ve_lo, ve_hi = _band(np.array([r.v_error for r in runs]))
        # the t-band can leave the metric's range (few runs, skewed counts): clip it there
        pd_lo, pd_hi = np.clip(pd_lo, 0.0, S), np.clip(pd_hi, 0.0, S)
        ve_lo, ve_hi = np.maximum(ve_lo, 0.0), np.maximum(ve_hi, 0.0)
        out.append(
            LearningSetting(
                name=name,
                phi=phi,
                policy_diff_mean=pd_mean,
                policy_diff_band=(pd_lo, pd_hi),
                v_error_mean=ve_mean,
                v_error_band=(ve_lo, ve_hi),
                q_error_mean=np.mean([r.q_error for r in runs], axis=0),
                first_optimal_steps=[r.first_optimal_step for r in runs],
                settled_steps=[r.settled_step for r in runs],
                final_policy_diff=[int(r.policy_diff[-1]) for r in runs],
                final_v_error=[float(r.v_error[-1]) for r in runs],
            )
        )
    return LearningResult(
        checkpoints=checkpoints,
        settings=out,
        step_size=f"alpha = 1 / N(s,a)^{config.step_exponent:g}, N(s,a) counting the current visit",
        band="mean +- t_{0.975, runs-1} * sd / sqrt(runs) (95% confidence band of the mean), "
        "clipped to [0, S] for PolicyDiff and to >= 0 for the value error",
    )


def run_shape(
    config: ShapeConfig, problem: ShapeProblem, progress: Callable[[int], None] | None = None
) -> ShapeResult:
    """Shape, verify and (with ``config.learn``) compare learning."""
    R_shaped = shaped_reward(problem.P, problem.R, problem.gamma, problem.phi)
    check = verify_shaping(problem.P, problem.R, problem.gamma, problem.phi, config.tolerance)
    learning = run_learning(config, problem, check, progress) if config.learn else None
    return ShapeResult(config, problem, R_shaped, check, learning)


def _per_state(values: np.ndarray) -> list[list[float]]:
    return [[float(x) for x in row] for row in values]


def _actions(problem: ShapeProblem, policy: np.ndarray) -> list[str]:
    return [problem.action_names[int(a)] for a in policy]


def _action_sets(problem: ShapeProblem, sets: list[frozenset[int]]) -> list[list[str]]:
    return [[problem.action_names[a] for a in sorted(actions)] for actions in sets]


def learning_dict(learning: LearningResult) -> dict[str, Any]:
    """The ``learning`` block of summary.json results."""
    return {
        "step_size": learning.step_size,
        "band": learning.band,
        "checkpoints": learning.checkpoints.tolist(),
        "settings": [
            {
                "name": s.name,
                "phi": s.phi.tolist(),
                "settled_runs": s.settled_runs,
                "runs": len(s.settled_steps),
                "median_settled_step": s.median_settled_step,
                "median_first_optimal_step": s.median_first_optimal_step,
                "settled_steps": s.settled_steps,
                "first_optimal_steps": s.first_optimal_steps,
                "final_policy_diff_mean": float(np.mean(s.final_policy_diff)),
                "final_v_error_mean": float(np.mean(s.final_v_error)),
                "policy_diff_mean": s.policy_diff_mean.tolist(),
                "v_error_mean": s.v_error_mean.tolist(),
            }
            for s in learning.settings
        ],
    }


def results_dict(result: ShapeResult) -> dict[str, Any]:
    """The ``results`` block of summary.json."""
    problem, check = result.problem, result.check
    out: dict[str, Any] = {
        "mdp": problem.source,
        "gamma": problem.gamma,
        "index_base": problem.index_base,
        "states": problem.state_numbers,
        "state_names": list(problem.state_names) if problem.state_names else None,
        "actions": list(problem.action_names),
        "phi_expression": result.config.phi.strip(),
        "phi": problem.phi.tolist(),
        "reward": _per_state(problem.R),
        "shaped_reward": _per_state(result.shaped_reward),
        "optimal_policy": _actions(problem, check.optimal_policy),
        "shaped_optimal_policy": _actions(problem, check.shaped_optimal_policy),
        "optimal_actions": _action_sets(problem, check.optimal_actions),
        "shaped_optimal_actions": _action_sets(problem, check.shaped_optimal_actions),
        "policy_invariant": check.policy_invariant,
        "action_gap_max_difference": check.action_gap_max_difference,
        "value_identity_max_error": check.value_identity_max_error,
        "value_identity_holds": check.value_identity_holds,
        "v_star": check.v.tolist(),
        "shaped_v_star": check.v_shaped.tolist(),
        "shaped_value_max_abs": check.shaped_value_max_abs,
        "vstar_potential_zero_value": result.vstar_zero,
        "tolerance": check.tolerance,
        "optimal_actions_tolerance": check.optimal_tolerance,
        "rounding_allowance": check.rounding_allowance,
        "tolerance_rule": tolerance_rule(result.config.tolerance),
        "identities_hold": result.identities_hold,
    }
    if result.learning is not None:
        out["learning"] = learning_dict(result.learning)
    return out

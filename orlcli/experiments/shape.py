"""``orl shape`` engine: shape an MDP's reward with a potential, verify, optionally learn on it.

Steps (assignment part 3, "Potential-based reward shaping"; Ng, Harada & Russell 1999):

1. the MDP: S-state RiverSwim (``orlcli.envs.riverswim``) or the model of a JSON file
   (``orlcli.mdp.mdpfile``), which the CLI reads into ``ShapeConfig.model``
   (``orlcli.inputs.load_mdp``); the discount is ``gamma``;
2. the potential: an expression in s (numbered from ``index_base``) and n
   (``orlcli.mdp.potential``), or ``vstar`` for Phi = V*_M; refused when it is so large
   that float64 cannot verify the identities at ``tolerance`` (its rounding in M' would
   exceed M's tolerance, and "holds" would mean nothing);
3. R' = R + gamma P Phi - Phi (``orlcli.mdp.shaping``), and the checks: the optimal
   policy sets coincide, V*_{M'} = V*_M - Phi, and V*_{M'} = 0 when Phi = V*_M;
4. with ``learn``: tabular Q-learning (``orlcli.algos.qlearning``) for Phi = 0, the
   given Phi and Phi = V*_M, ``runs`` runs of ``steps`` steps from state 1, every
   setting of run i on the same random stream. Curves of PolicyDiff(t) and
   ||V* - V_t||_inf (M's terms) with a 95% confidence band of the mean over runs, and
   per run the step from which the greedy policy stays optimal.

The learning runs are the trials of ``orlcli.sweep.run_sweep``: one ``LearningTrial``
per run, one ``LearningRun`` record back, logged as it finishes, so ``--resume`` and
``--dask`` work as for every sweep. ``load_problem`` builds and checks the problem (a
``ConfigError`` before any run directory exists); ``run_shape`` computes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Unpack

import numpy as np

from orlcli.errors import ConfigError, check_range
from orlcli.mdp.mdpfile import MDPFile
from orlcli.mdp.potential import VSTAR, parse_potential
from orlcli.mdp.shaping import (
    DEFAULT_TOLERANCE,
    ROUNDING_FACTOR,
    ShapingCheck,
    largest_verifiable_potential,
    optimal_tolerance,
    rounding_allowance,
    shaped_reward,
    solve_q,
    tolerance_rule,
    verifiable_potential,
    verify_shaping,
)
from orlcli.parallel import check_workers
from orlcli.records import UNRECORDED, Table
from orlcli.sweep import SweepSettings, run_sweep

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
    seed: int = 0  # run seed; learning run i uses child i of it
    # mdp's model, read by the CLI (orlcli.inputs.load_mdp); summary.json records mdp instead
    model: MDPFile | None = field(default=None, compare=False, repr=False, metadata=UNRECORDED)

    def __post_init__(self) -> None:
        if self.model is not None and self.mdp is None:
            raise ConfigError("mdp", "the path of the file the model was read from", None)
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
        check_range("runs", self.runs, 1, 10_000, "an integer from 1 to 10000")
        check_range("steps", self.steps, 1, 100_000_000, "an integer from 1 to 1e8")
        check_range("epsilon", self.epsilon, 0.0, 1.0, "a probability in [0, 1]")
        if not 0.5 < self.step_exponent <= 1.0:
            raise ConfigError(
                "step_exponent", "a number in (0.5, 1] (Robbins-Monro)", self.step_exponent
            )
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
    q_star: np.ndarray  # Q*_M, solved once: the check of Phi's size needs it, verify reuses it

    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def state_numbers(self) -> list[int]:
        return list(range(self.index_base, self.index_base + self.n_states))


def load_problem(config: ShapeConfig) -> ShapeProblem:
    """Build the MDP, solve it and evaluate Phi; every input problem is a ``ConfigError`` here,
    including a potential too large for float64 to verify the identities at the tolerance."""
    if config.mdp is not None:
        loaded = config.model
        if loaded is None:
            raise ConfigError(
                "mdp",
                "a file read into ShapeConfig.model (orlcli.inputs.load_mdp)",
                str(config.mdp),
            )
        P, R = loaded.P, loaded.R
        source, state_names, action_names = str(config.mdp), loaded.state_names, loaded.action_names
    else:
        from orlcli.envs.riverswim import ACTION_NAMES, riverswim_model

        P, R = riverswim_model(config.states or DEFAULT_STATES)
        source, state_names, action_names = "riverswim", None, ACTION_NAMES
    q_star = solve_q(P, R, config.gamma)
    if config.is_vstar:
        phi = q_star.max(axis=1)
    else:
        phi = parse_potential(config.phi).values(P.shape[0], config.index_base)
    if not verifiable_potential(q_star, config.gamma, phi, config.tolerance):
        raise _unverifiable(config, q_star, phi)
    return ShapeProblem(
        P,
        R,
        float(config.gamma),
        phi,
        source,
        state_names,
        tuple(action_names),
        config.index_base,
        q_star,
    )


def _unverifiable(config: ShapeConfig, q_star: np.ndarray, phi: np.ndarray) -> ConfigError:
    """Why float64 cannot verify this Phi at ``--tolerance``, in one line."""
    size = float(np.max(np.abs(phi)))
    allowance = rounding_allowance(config.gamma, phi)
    tol_m = optimal_tolerance(q_star, config.tolerance)
    limit = largest_verifiable_potential(q_star, config.gamma, config.tolerance)
    return ConfigError(
        "phi",
        "a potential small enough for float64 to verify the identities at --tolerance "
        f"{config.tolerance:g}: max|Phi| = {size:.3g} brings rounding of up to {allowance:.3g} "
        f"({ROUNDING_FACTOR:g} * eps * max|Phi| / (1 - gamma)) into M', above M's tolerance "
        f"{tol_m:.3g} (--tolerance * max(1, max|Q*_M|)), so 'holds' would mean nothing; "
        f"use max|Phi| <= {limit:.3g} or a larger --tolerance",
        config.phi.strip(),
    )


# ----------------------------------------------------------------------------- CSV rows


@dataclass(frozen=True)
class RewardRow:
    """Row of rewards.csv: the assignment's five columns first, then how ``state`` is numbered."""

    state: int
    action: str
    reward: float
    shaped_reward: float
    phi: float
    index_base: int


@dataclass(frozen=True)
class ValueRow:
    """Row of values.csv: V* of M and M' at one state, and the optimal actions (space-separated)."""

    state: int
    phi: float
    v_star: float
    shaped_v_star: float
    v_star_minus_phi: float
    optimal_actions: str
    shaped_optimal_actions: str
    index_base: int


@dataclass(frozen=True)
class CurvePoint:
    """Row of learning_curves.csv: one setting at one checkpoint, means and clipped bands."""

    setting: str
    step: int
    policy_diff_mean: float
    policy_diff_lo: float
    policy_diff_hi: float
    v_error_mean: float
    v_error_lo: float
    v_error_hi: float
    q_error_mean: float


@dataclass(frozen=True)
class RunOutcome:
    """Row of learning_runs.csv: how one run of one setting ended."""

    setting: str
    run: int
    first_optimal_step: int | None
    settled_step: int | None
    final_policy_diff: int
    final_v_error: float


# ----------------------------------------------------------------------------- learning


@dataclass(frozen=True)
class LearningTrial:
    """One learning run: every setting's learner on the stream of child ``run`` of the seed."""

    run: int
    P: np.ndarray
    R: np.ndarray
    gamma: float
    phis: tuple[np.ndarray, ...]  # one potential per setting
    steps: int
    checkpoints: np.ndarray
    seq: np.random.SeedSequence
    qstar: np.ndarray  # Q*_M
    optimal: np.ndarray  # optimal[s, a]: a is an optimal action of M at s
    epsilon: float
    omega: float

    @property
    def key(self) -> str:
        return f"run-{self.run}"


@dataclass(frozen=True)
class LearnerTrace:
    """One setting's learner in one run: its metrics at the checkpoints (M's terms)."""

    policy_diff: tuple[int, ...]
    v_error: tuple[float, ...]
    q_error: tuple[float, ...]
    first_optimal_step: int | None  # first t with an optimal greedy policy; None: never
    settled_step: int | None  # t from which it stays optimal; None: not optimal at the end


@dataclass(frozen=True)
class LearningRun:
    """The result of one ``LearningTrial``: one trace per setting (a line of trials.jsonl)."""

    run: int
    traces: tuple[LearnerTrace, ...]


def run_learning_trial(trial: LearningTrial) -> LearningRun:
    """Run one trial (module level, so worker processes and Dask workers can import it)."""
    from orlcli.algos.qlearning import LearnerSpec, q_learning
    from orlcli.seeding import generator

    runs = q_learning(
        trial.P,
        trial.R,
        trial.gamma,
        [LearnerSpec(phi) for phi in trial.phis],
        trial.steps,
        trial.checkpoints,
        generator(trial.seq),
        trial.qstar,
        trial.optimal,
        epsilon=trial.epsilon,
        omega=trial.omega,
        start_state=0,
    )
    traces = tuple(
        LearnerTrace(
            policy_diff=tuple(r.policy_diff.tolist()),
            v_error=tuple(r.v_error.tolist()),
            q_error=tuple(r.q_error.tolist()),
            first_optimal_step=r.first_optimal_step,
            settled_step=r.settled_step,
        )
        for r in runs
    )
    return LearningRun(trial.run, traces)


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

    def curve_points(self) -> list[CurvePoint]:
        return [
            CurvePoint(
                st.name,
                int(t),
                float(st.policy_diff_mean[i]),
                float(st.policy_diff_band[0][i]),
                float(st.policy_diff_band[1][i]),
                float(st.v_error_mean[i]),
                float(st.v_error_band[0][i]),
                float(st.v_error_band[1][i]),
                float(st.q_error_mean[i]),
            )
            for st in self.settings
            for i, t in enumerate(self.checkpoints)
        ]

    def run_outcomes(self) -> list[RunOutcome]:
        return [
            RunOutcome(
                st.name,
                i,
                st.first_optimal_steps[i],
                st.settled_steps[i],
                st.final_policy_diff[i],
                st.final_v_error[i],
            )
            for st in self.settings
            for i in range(len(st.settled_steps))
        ]


def checkpoint_steps(steps: int, count: int = CHECKPOINTS) -> np.ndarray:
    """About ``count`` distinct, geometrically spaced steps from 1 to ``steps``."""
    return np.unique(np.round(np.geomspace(1, steps, count)).astype(np.int64))


def learning_settings(
    config: ShapeConfig, problem: ShapeProblem, vstar: np.ndarray
) -> list[tuple[str, np.ndarray]]:
    """Phi = 0, the given Phi and Phi = V*, without repeating a potential."""
    settings = [("Phi = 0", np.zeros(problem.n_states))]
    if not config.is_vstar and np.any(problem.phi != 0.0):
        settings.append((f"Phi = {config.phi.strip()}", problem.phi))
    settings.append(("Phi = V*", vstar))
    return settings


def learning_trials(
    config: ShapeConfig, problem: ShapeProblem, check: ShapingCheck
) -> list[LearningTrial]:
    """One trial per run, run i on child i of the seed (so every setting shares its stream)."""
    from orlcli.seeding import child_sequences

    phis = tuple(phi for _, phi in learning_settings(config, problem, check.v))
    optimal = np.zeros(check.q.shape, dtype=bool)
    for s, actions in enumerate(check.optimal_actions):
        optimal[s, sorted(actions)] = True
    checkpoints = checkpoint_steps(config.steps)
    return [
        LearningTrial(
            run=i,
            P=problem.P,
            R=problem.R,
            gamma=problem.gamma,
            phis=phis,
            steps=config.steps,
            checkpoints=checkpoints,
            seq=seq,
            qstar=check.q,
            optimal=optimal,
            epsilon=config.epsilon,
            omega=config.step_exponent,
        )
        for i, seq in enumerate(child_sequences(config.seed, config.runs))
    ]


def summarise_learning(
    config: ShapeConfig, problem: ShapeProblem, check: ShapingCheck, runs: list[LearningRun]
) -> LearningResult:
    """Means and clipped 95% bands over the runs, and each run's outcome, per setting."""
    from orlcli.stats import t_band

    S = problem.n_states
    out = []
    for k, (name, phi) in enumerate(learning_settings(config, problem, check.v)):
        traces = [r.traces[k] for r in runs]
        pd_mean, pd_lo, pd_hi = t_band(np.array([t.policy_diff for t in traces], dtype=float))
        ve_mean, ve_lo, ve_hi = t_band(np.array([t.v_error for t in traces]))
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
                q_error_mean=np.mean([t.q_error for t in traces], axis=0),
                first_optimal_steps=[t.first_optimal_step for t in traces],
                settled_steps=[t.settled_step for t in traces],
                final_policy_diff=[int(t.policy_diff[-1]) for t in traces],
                final_v_error=[float(t.v_error[-1]) for t in traces],
            )
        )
    return LearningResult(
        checkpoints=checkpoint_steps(config.steps),
        settings=out,
        step_size=f"alpha = 1 / N(s,a)^{config.step_exponent:g}, N(s,a) counting the current visit",
        band="mean +- t_{0.975, runs-1} * sd / sqrt(runs) (95% confidence band of the mean), "
        "clipped to [0, S] for PolicyDiff and to >= 0 for the value error",
    )


# ----------------------------------------------------------------------------- result


@dataclass(frozen=True)
class Identity:
    """One identity of shaping, checked: the claim, what was measured, and whether it holds."""

    claim: str
    measure: str  # what ``value`` is
    value: float
    holds: bool  # ``value`` is within the tolerance of the M-vs-M' checks


def _per_state(values: np.ndarray) -> list[list[float]]:
    return [[float(x) for x in row] for row in values]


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

    def identities(self) -> list[Identity]:
        """Policy invariance and the value identity, and V*_{M'} = 0 for Phi = V*_M."""
        check = self.check
        out = [
            Identity(
                "optimal policies of M and M' coincide",
                "max action-gap difference",
                check.action_gap_max_difference,
                check.policy_invariant,
            ),
            Identity(
                "V*_M' = V*_M - Phi",
                "max error",
                check.value_identity_max_error,
                check.value_identity_holds,
            ),
        ]
        if self.vstar_zero is not None:
            out.append(
                Identity(
                    "Phi = V*_M gives V*_M' = 0",
                    "max |V*_M'|",
                    check.shaped_value_max_abs,
                    self.vstar_zero,
                )
            )
        return out

    @property
    def identities_hold(self) -> bool:
        return all(identity.holds for identity in self.identities())

    def _actions(self, policy: np.ndarray) -> list[str]:
        return [self.problem.action_names[int(a)] for a in policy]

    def _action_sets(self, sets: list[frozenset[int]]) -> list[list[str]]:
        return [[self.problem.action_names[a] for a in sorted(actions)] for actions in sets]

    def reward_rows(self) -> list[RewardRow]:
        problem = self.problem
        return [
            RewardRow(
                number,
                problem.action_names[a],
                float(problem.R[s, a]),
                float(self.shaped_reward[s, a]),
                float(problem.phi[s]),
                problem.index_base,
            )
            for s, number in enumerate(problem.state_numbers)
            for a in range(len(problem.action_names))
        ]

    def value_rows(self) -> list[ValueRow]:
        problem, check = self.problem, self.check
        optimal = self._action_sets(check.optimal_actions)
        shaped_optimal = self._action_sets(check.shaped_optimal_actions)
        return [
            ValueRow(
                number,
                float(problem.phi[s]),
                float(check.v[s]),
                float(check.v_shaped[s]),
                float(check.v[s] - problem.phi[s]),
                " ".join(optimal[s]),
                " ".join(shaped_optimal[s]),
                problem.index_base,
            )
            for s, number in enumerate(problem.state_numbers)
        ]

    def tables(self) -> tuple[Table, ...]:
        tables = [
            Table("rewards.csv", RewardRow, self.reward_rows()),
            Table("values.csv", ValueRow, self.value_rows()),
        ]
        if self.learning is not None:
            tables.append(Table("learning_curves.csv", CurvePoint, self.learning.curve_points()))
            tables.append(Table("learning_runs.csv", RunOutcome, self.learning.run_outcomes()))
        return tuple(tables)

    def results(self) -> dict[str, Any]:
        """The ``results`` block of summary.json."""
        problem, check = self.problem, self.check
        out: dict[str, Any] = {
            "mdp": problem.source,
            "gamma": problem.gamma,
            "index_base": problem.index_base,
            "states": problem.state_numbers,
            "state_names": list(problem.state_names) if problem.state_names else None,
            "actions": list(problem.action_names),
            "phi_expression": self.config.phi.strip(),
            "phi": problem.phi.tolist(),
            "reward": _per_state(problem.R),
            "shaped_reward": _per_state(self.shaped_reward),
            "optimal_policy": self._actions(check.optimal_policy),
            "shaped_optimal_policy": self._actions(check.shaped_optimal_policy),
            "optimal_actions": self._action_sets(check.optimal_actions),
            "shaped_optimal_actions": self._action_sets(check.shaped_optimal_actions),
            "policy_invariant": check.policy_invariant,
            "action_gap_max_difference": check.action_gap_max_difference,
            "value_identity_max_error": check.value_identity_max_error,
            "value_identity_holds": check.value_identity_holds,
            "v_star": check.v.tolist(),
            "shaped_v_star": check.v_shaped.tolist(),
            "shaped_value_max_abs": check.shaped_value_max_abs,
            "vstar_potential_zero_value": self.vstar_zero,
            "tolerance": check.tolerance,
            "optimal_actions_tolerance": check.optimal_tolerance,
            "rounding_allowance": check.rounding_allowance,
            "tolerance_rule": tolerance_rule(self.config.tolerance),
            "identities_hold": self.identities_hold,
        }
        learning = self.learning
        if learning is not None:
            out["learning"] = {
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
        return out


def run_shape(
    config: ShapeConfig, *, problem: ShapeProblem | None = None, **sweep: Unpack[SweepSettings]
) -> ShapeResult:
    """Shape, verify and (with ``config.learn``) compare learning; same numbers for any workers.

    ``problem`` is ``load_problem(config)``, loaded here when not given (the CLI loads it
    first, so a bad file or potential is refused before a run directory exists). The
    learning runs go through ``orlcli.sweep.run_sweep``: its ``log`` keeps each finished run
    (and skips the runs it already holds), ``dask_address`` sends them to a Dask scheduler.
    """
    check_workers(sweep.get("workers", 1))
    if problem is None:
        problem = load_problem(config)
    R_shaped = shaped_reward(problem.P, problem.R, problem.gamma, problem.phi)
    check = verify_shaping(
        problem.P, problem.R, problem.gamma, problem.phi, config.tolerance, q=problem.q_star
    )
    learning = None
    if config.learn:
        runs = run_sweep(
            run_learning_trial,
            learning_trials(config, problem, check),
            LearningRun,
            description="Q-learning runs",
            **sweep,
        )
        learning = summarise_learning(config, problem, check, runs)
    return ShapeResult(config, problem, R_shaped, check, learning)

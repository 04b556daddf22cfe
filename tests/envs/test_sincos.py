"""The simulator's sine and cosine (``orlcli.envs.sincos``) and the kernels built on it.

The transcription defines the double pole's sin and cos for |x| < 105414336 on every
platform (the branch-free ``sincos`` below 0.855, ``wide_sin_cos`` above), and libm
serves beyond. The compiled code computes its Python source, and the scalar and
vectorised kernels agree bit for bit everywhere: those tests run everywhere. The
comparisons with this machine's ``math.sin``/``math.cos`` only hold where libm is the
transcribed one, glibc 2.36's x86-64 FMA build, and are skipped elsewhere.
"""

from __future__ import annotations

import contextlib
import math
import platform
from collections.abc import Iterator

import numpy as np
import pytest
from numba import njit

from orlcli.envs import doublepole as dp
from orlcli.envs import sincos as glibc

TABLE_LIMIT = 0.85546875  # the end of the branch-free range
HALF_PI_LIMIT = 2.4262638092041016  # the end of glibc's pi/2 - |x| path
REDUCE_LIMIT = 105414336.0  # the end of the transcribed range


def _has_fma_glibc() -> bool:
    try:
        flags = set(open("/proc/cpuinfo", encoding="ascii", errors="replace").read().split())
    except OSError:
        return False
    return platform.libc_ver()[0] == "glibc" and {"fma", "avx2"} <= flags


needs_glibc_fma = pytest.mark.skipif(
    not _has_fma_glibc(), reason="the transcription is of glibc's x86-64 FMA build"
)


@njit(cache=True)
def _both(xs: np.ndarray):
    ours = np.empty((xs.size, 2))
    libm = np.empty((xs.size, 2))
    for j in range(xs.size):
        ours[j, 0], ours[j, 1] = glibc.sin_cos(xs[j])
        libm[j, 0] = math.sin(xs[j])
        libm[j, 1] = math.cos(xs[j])
    return ours, libm


@njit(cache=True)
def _branch_free(xs: np.ndarray):
    out = np.empty((xs.size, 2))
    exact = np.empty(xs.size, dtype=np.bool_)
    for j in range(xs.size):
        out[j, 0], out[j, 1], exact[j] = glibc.sincos(xs[j])
    return out, exact


@njit(cache=True)
def _wide(xs: np.ndarray) -> np.ndarray:
    out = np.empty((xs.size, 2))
    for j in range(xs.size):
        out[j, 0], out[j, 1] = glibc.wide_sin_cos(xs[j])
    return out


def _bits(a: np.ndarray) -> np.ndarray:
    return a.view(np.uint64)


def _with_neighbours(xs: np.ndarray) -> np.ndarray:
    xs = np.asarray(xs, dtype=np.float64)
    return np.concatenate([xs, np.nextafter(xs, -np.inf), np.nextafter(xs, np.inf)])


def _boundaries() -> np.ndarray:
    """Each path's ends and glibc's n = 1 / n = 2 turns, with their neighbouring doubles."""
    k = np.arange(1.0, 4097.0)
    return _with_neighbours(
        np.concatenate(
            [
                [2.0**-27, 0.126, TABLE_LIMIT, HALF_PI_LIMIT, REDUCE_LIMIT],
                [math.pi / 2, math.pi / 2 - 0.126, math.pi / 2 + 0.126],
                k * (math.pi / 2),  # reduced argument near 0
                (k - 0.5) * (math.pi / 2),  # n changes
                np.round(np.geomspace(4097.0, 6.7e7, 2000)) * (math.pi / 2),
            ]
        )
    )


def _per_path(rng: np.random.Generator, size: int) -> np.ndarray:
    """``size`` random arguments on each path and both sides of its branches, one sign."""
    k = rng.integers(1, 67_000_000, size).astype(np.float64)
    return np.concatenate(
        [
            rng.uniform(0.0, 0.86, size),  # do_sin/do_cos of x, both sides of 0.126
            rng.uniform(0.85, 2.43, size),  # pi/2 - |x|
            rng.uniform(math.pi / 2 - 0.13, math.pi / 2 + 0.13, size),  # its Taylor branch
            rng.uniform(2.42, 100.0, size),  # reduce_sincos
            np.exp(rng.uniform(math.log(100.0), math.log(REDUCE_LIMIT), size)),
            k * (math.pi / 2) * (1.0 + rng.uniform(-1e-15, 1e-15, size)),  # b near 0
        ]
    )


def _assert_equals_libm(xs: np.ndarray) -> None:
    xs = np.concatenate([xs, -xs])
    xs = xs[np.abs(xs) < REDUCE_LIMIT]
    ours, libm = _both(xs)
    np.testing.assert_array_equal(_bits(ours), _bits(libm))


@needs_glibc_fma
def test_transcription_equals_this_machines_libm_on_every_path_and_row() -> None:
    """The quick check: every table row, each path's ends, multiples of pi/2 and a sample."""
    rng = np.random.default_rng(36)
    xs = np.concatenate([glibc.check_arguments(), _boundaries(), _per_path(rng, 40_000)])
    assert xs.size > 200_000
    _assert_equals_libm(xs)
    assert glibc.matches_libm()


@pytest.mark.slow
@needs_glibc_fma
def test_transcription_equals_libm_bit_for_bit_on_millions_of_angles() -> None:
    rng = np.random.default_rng(2008)
    _assert_equals_libm(
        np.concatenate(
            [
                _per_path(rng, 2_500_000),
                rng.uniform(0.0, 0.13, 2_000_000),  # both sides of the Taylor branch at 0.126
                rng.uniform(0.0, 1e-7, 200_000),  # both sides of 2**-27
                np.ldexp(rng.uniform(0.5, 1.0, 100_000), rng.integers(-1074, -20, 100_000)),
                _with_neighbours(rng.integers(1, 67_000_000, 1_000_000) * (math.pi / 2)),
                _boundaries(),
                glibc.check_arguments(),
            ]
        )
    )


def test_the_branch_free_range_ends_at_0855() -> None:
    xs = np.array([TABLE_LIMIT, -TABLE_LIMIT, 1.0, -3.0, 1e300, np.inf, -np.inf, np.nan])
    assert not _branch_free(xs)[1].any()
    below = np.nextafter(np.array([TABLE_LIMIT, -TABLE_LIMIT]), 0.0)
    assert _branch_free(below)[1].all()


def test_sin_cos_is_sincos_inside_and_wide_sin_cos_outside() -> None:
    rng = np.random.default_rng(5)
    xs = np.concatenate(
        [
            glibc.check_arguments(),
            _boundaries(),
            rng.uniform(-4.0, 4.0, 20_000),
            [1e9, -1e300, np.inf, -np.inf, np.nan],
        ]
    )
    branch_free, exact = _branch_free(xs)
    assert 0.1 < exact.mean() < 0.9
    expected = np.where(exact[:, None], branch_free, _wide(xs))
    np.testing.assert_array_equal(_bits(_both(xs)[0]), _bits(expected))


def test_libm_serves_only_beyond_the_bound() -> None:
    """At and beyond 105414336 (and for inf and NaN) sin_cos is libm; just below, it is not."""
    beyond = np.array([REDUCE_LIMIT, np.nextafter(REDUCE_LIMIT, np.inf), 1e9, 1e300, np.inf])
    beyond = np.concatenate([beyond, -beyond, [np.nan]])
    ours, libm = _both(beyond)
    np.testing.assert_array_equal(_bits(ours), _bits(libm))
    below = np.nextafter(REDUCE_LIMIT, 0.0)
    with plain_python():
        source = glibc.wide_sin_cos(below)
    assert tuple(_wide(np.array([below]))[0]) == source


# --- the compiled code is its source -----------------------------------------------------


def _scaled(v: float) -> tuple[int, int]:
    """(m, e) with v = m * 2**e exactly."""
    mantissa, exponent = math.frexp(v)
    return int(mantissa * 2.0**53), exponent - 53


def exact_fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once, in plain Python (an int's true division rounds correctly).

    An exact zero takes IEEE's sign: -0 only for (-0) + (-0), as in round to nearest.
    """
    if not all(math.isfinite(v) for v in (a, b, c)):
        return a * b + c
    (ma, ea), (mb, eb), (mc, ec) = _scaled(a), _scaled(b), _scaled(c)
    mp, ep = ma * mb, ea + eb
    e = min(ep, ec)
    total = (mp << (ep - e)) + (mc << (ec - e))
    if total != 0:
        try:
            return float(total << e) if e >= 0 else total / (1 << -e)
        except OverflowError:
            return math.inf if total > 0 else -math.inf
    negative_product = mp == 0 and math.copysign(1.0, a) * math.copysign(1.0, b) < 0
    return -0.0 if negative_product and c == 0 and math.copysign(1.0, c) < 0 else 0.0


@contextlib.contextmanager
def plain_python() -> Iterator[None]:
    """The module's compiled functions replaced by their Python source, ``fma`` by ``exact_fma``.

    Compile first, then enter: nothing may be compiled while the names are swapped.
    """
    names = ("_do_sin_cos", "sincos", "wide_sin_cos", "sin_cos")
    saved = {name: getattr(glibc, name) for name in (*names, "fma")}
    try:
        glibc.fma = exact_fma
        for name in names:
            setattr(glibc, name, saved[name].py_func)
        yield
    finally:
        for name, function in saved.items():
            setattr(glibc, name, function)


def test_compiled_transcription_equals_its_python_source() -> None:
    """On every path, branch and table row: so it computes the written operations anywhere."""
    rng = np.random.default_rng(11)
    xs = np.concatenate(
        [
            glibc.check_arguments()[::500],
            _boundaries()[::101],
            _per_path(rng, 25),
            [0.0, -0.0, 5e-324, -5e-324, 1e-300],
        ]
    )
    xs = np.concatenate([xs, -xs])
    assert xs.size > 1000
    compiled = _both(xs)[0]
    with plain_python():
        source = np.array([glibc.sin_cos(float(x)) for x in xs])
    np.testing.assert_array_equal(_bits(compiled), _bits(source))


# --- the kernels ------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _transcription(x: float):
    sin, cos = glibc.sin_cos(x)
    return sin, cos, abs(x) < REDUCE_LIMIT


@njit(cache=True, inline="always")
def _libm_only(x: float):
    return math.sin(x), math.cos(x), True


@njit(cache=True, inline="always")
def _below_table_limit(x: float):
    sin, cos = glibc.sin_cos(x)
    return sin, cos, abs(x) < TABLE_LIMIT


@njit(cache=True, inline="always")
def _below_half_pi_limit(x: float):
    sin, cos = glibc.sin_cos(x)
    return sin, cos, abs(x) < HALF_PI_LIMIT


@njit(cache=True)
def _accelerations_with(libm: bool, force, y1, y2, y3, y4, y5):
    if libm:
        return dp._accelerations(_libm_only, force, y1, y2, y3, y4, y5)[:3]
    return dp._accelerations(_transcription, force, y1, y2, y3, y4, y5)[:3]


@njit(cache=True)
def _step_with(libm: bool, force, y0, y1, y2, y3, y4, y5):
    exact = True
    for _ in range(dp.SUBSTEPS):
        if libm:
            y0, y1, y2, y3, y4, y5, ok = dp._rk4(_libm_only, force, y0, y1, y2, y3, y4, y5)
        else:
            y0, y1, y2, y3, y4, y5, ok = dp._rk4(_transcription, force, y0, y1, y2, y3, y4, y5)
        exact = exact and ok
    return np.array([y0, y1, y2, y3, y4, y5]), exact


@njit(cache=True)
def _left(force, y0, y1, y2, y3, y4, y5):
    """Whether a stage angle of this control step reached 0.855, and whether 2.426."""
    below_table = True
    below_half_pi = True
    for _ in range(dp.SUBSTEPS):
        ok = dp._rk4(_below_half_pi_limit, force, y0, y1, y2, y3, y4, y5)[6]
        below_half_pi = below_half_pi and ok
        y0, y1, y2, y3, y4, y5, ok = dp._rk4(_below_table_limit, force, y0, y1, y2, y3, y4, y5)
        below_table = below_table and ok
    return not below_table, not below_half_pi


@njit(cache=True)
def _surviving_steps_that_left(theta: np.ndarray):
    """An episode's steps, before its last, whose stage angles reached 0.855 and 2.426."""
    y0, y1, y2, y3, y4, y5 = dp.START_STATE
    table = 0
    half_pi = 0
    for _ in range(dp.MAX_STEPS):
        force = dp.force_of(dp.policy_output_scalars(theta, y0, y1, y2, y3, y4, y5))
        left_table, left_half_pi = _left(force, y0, y1, y2, y3, y4, y5)
        y0, y1, y2, y3, y4, y5, failed = dp.step_scalars(force, y0, y1, y2, y3, y4, y5)
        if failed:
            break
        table += left_table
        half_pi += left_half_pi
    return table, half_pi


def test_the_scalar_kernel_takes_the_transcription_on_every_path() -> None:
    """Not libm: where a libm differs from the transcription in a last bit, this still holds."""
    rng = np.random.default_rng(9)
    stepped = 0
    for scale in (0.6, 2.0, 30.0):
        for _ in range(100):
            state = rng.uniform(-1, 1, 6) * [1, 5, scale, 5, scale, 5]
            force = float(rng.uniform(-300, 300))
            expected_accelerations = _accelerations_with(False, force, *state[1:])
            assert dp.accelerations(force, *state[1:]) == expected_accelerations
            expected, exact = _step_with(False, force, *state)
            assert exact
            y = state.copy()
            dp.control_step(force, y)
            np.testing.assert_array_equal(y, expected)
            stepped += 1
    assert stepped == 300


@pytest.mark.parametrize("force", [0.0, 9.0, -250.0])
@pytest.mark.parametrize(
    "state",
    [
        [0.0, 0.0, 2e8, 0.0, -2e8, 0.0],
        [0.1, -0.5, -1.5e9, 2.0, 3e12, -4.0],
        [0.0, 0.0, 1e300, 0.0, -1e300, 0.0],
    ],
)
def test_a_step_beyond_the_bound_takes_libm(state: list[float], force: float) -> None:
    """Every angle of these steps is beyond the bound, so the step is libm's alone, bit for bit.

    The branch-free transcription's values there are wrong, so neither kernel may use them.
    """
    y = np.array(state)
    assert not _branch_free(np.array([state[2], state[4]]))[1].any()
    assert glibc.sincos(state[2])[:2] != (math.sin(state[2]), math.cos(state[2]))
    assert dp.accelerations(force, *state[1:]) == _accelerations_with(True, force, *state[1:])
    dp.control_step(force, y)
    np.testing.assert_array_equal(y, _step_with(True, force, *state)[0])
    _assert_the_vectorised_step_redoes([state, dp.START_STATE], force, [False, True])


@pytest.mark.parametrize("force", [0.0, -250.0])
@pytest.mark.parametrize(
    "state",
    [
        [0.0, 0.0, 0.9, 0.0, -0.9, 0.0],  # pi/2 - |x|, do_cos/do_sin from the table
        [0.1, -0.5, -1.5, 2.0, 1.6, -4.0],  # pi/2 - |x| in its Taylor branch
        [0.0, 0.0, 3.0, 0.0, -40.0, 0.0],  # reduce_sincos
        [0.0, 1.0, 1e7, 3.0, -6e7, 0.0],  # reduce_sincos, large n
    ],
)
def test_a_step_past_0855_is_the_transcription(state: list[float], force: float) -> None:
    """The vectorised step redoes it with the scalar one, which transcribes glibc there too."""
    y = np.array(state)
    dp.control_step(force, y)
    np.testing.assert_array_equal(y, _step_with(False, force, *state)[0])
    _assert_the_vectorised_step_redoes([state, dp.START_STATE, state], force, [False, True, False])


@needs_glibc_fma
@pytest.mark.parametrize(
    "state", [[0.1, -0.5, -1.5, 2.0, 1.6, -4.0], [0.0, 0.0, 3.0, 0.0, -40.0, 0.0]]
)
def test_a_step_past_0855_is_this_machines_libm(state: list[float]) -> None:
    y = np.array(state)
    dp.control_step(9.0, y)
    np.testing.assert_array_equal(y, _step_with(True, 9.0, *state)[0])


def _assert_the_vectorised_step_redoes(states, force: float, exact: list[bool]) -> None:
    lanes = np.array(states, dtype=np.float64).T.copy()
    n = lanes.shape[1]
    width = dp.padded_lanes(n, n + dp.LANE_WIDTH)
    yl = np.zeros((dp.N_STATE, width))
    yl[:, :n] = lanes
    w, z = np.empty_like(yl), np.empty_like(yl)
    forces = np.full(width, force)
    exact_lanes = np.empty(width, dtype=np.bool_)
    dp.step_lanes(n, forces, yl, w, z, exact_lanes)
    assert exact_lanes[:n].tolist() == exact
    for j in range(n):
        np.testing.assert_array_equal(z[:, j], dp.step_scalars(force, *lanes[:, j])[:6])


def test_vectorised_step_equals_the_scalar_one_where_stage_angles_leave_0855() -> None:
    """Fast-spinning poles at legal angles: their RK4 stages reach every path."""
    rng = np.random.default_rng(12)
    n = 4000
    states = rng.uniform(-1, 1, (n, 6)) * [2.4, 5, 0.628, 60, 0.628, 400]
    forces = rng.uniform(-300, 300, n)
    left = np.array([_left(forces[j], *states[j]) for j in range(n)])
    assert left[:, 0].sum() > 1000  # past 0.855
    assert left[:, 1].sum() > 500  # past 2.426
    assert (~left[:, 0]).sum() > 200  # vectorised throughout
    width = dp.padded_lanes(n, n)
    y = np.ascontiguousarray(states.T)
    w, z = np.empty_like(y), np.empty_like(y)
    exact = np.empty(width, dtype=np.bool_)
    dp.step_lanes(n, forces, y, w, z, exact)
    assert exact.tolist() == (~left[:, 0]).tolist()
    expected = np.array([dp.step_scalars(forces[j], *states[j])[:6] for j in range(n)])
    np.testing.assert_array_equal(z.T, expected)


def test_vectorised_rollout_equals_the_scalar_kernel_where_stage_angles_leave_0855() -> None:
    """Episodes that survive steps whose stage angles reach 0.855, and some 2.426."""
    rng = np.random.default_rng(13)
    thetas = np.concatenate(
        [
            np.array(dp.THETA_STAR) + rng.normal(0, 1.0, (1000, 6)),
            rng.uniform(-50, 50, (20_000, 6)),
            rng.normal(0, 5, (5000, 6)),
        ]
    )
    left = np.array([_surviving_steps_that_left(t) for t in thetas])
    chosen = thetas[left[:, 0] > 0]
    assert len(chosen) > 100
    assert (left[:, 1] > 0).sum() >= 1
    expected = dp._rollout_batch(chosen, dp.START_ARRAY, dp.MAX_STEPS)
    assert len(set(expected.tolist())) > 10
    np.testing.assert_array_equal(dp.rollout_linear(chosen), expected)
    np.testing.assert_array_equal(dp._rollout_lanes(chosen, dp.START_ARRAY, dp.MAX_STEPS), expected)


def _thetas(rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {
        # CMA-ES's candidates near theta*: long episodes, many balance all 1000 steps
        "near theta*": np.array(dp.THETA_STAR) + rng.normal(0, 0.3, (1500, 6)),
        # random search's box: forces of hundreds of newtons, stage angles on every path
        "random search": rng.uniform(-50, 50, (20_000, 6)),
        "wide": rng.normal(0, 5, (5000, 6)),
        "non-finite": np.array(
            [[np.nan] * 6, [np.inf] * 6, [-np.inf] * 6, [1e300] * 6, [0.0] * 6, [-0.0] * 6]
        ),
        "one": np.array([dp.THETA_STAR]),
        "none": np.zeros((0, 6)),
    }


@pytest.mark.parametrize("name", list(_thetas(np.random.default_rng(0))))
def test_vectorised_rollout_equals_the_scalar_kernel(name: str) -> None:
    thetas = _thetas(np.random.default_rng(7))[name]
    expected = dp._rollout_batch(thetas, dp.START_ARRAY, dp.MAX_STEPS)
    np.testing.assert_array_equal(dp._rollout_lanes(thetas, dp.START_ARRAY, dp.MAX_STEPS), expected)
    np.testing.assert_array_equal(dp.rollout_linear(thetas), expected)


@pytest.mark.parametrize(
    "start",
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # sin and cos of exact zeros
        [0.0, 0.0, 0.9, 0.0, -0.9, 0.0],  # starts outside the branch-free range
        [0.1, -0.2, 1e-9, 0.3, -1e-12, 0.1],  # tiny angles
        [0.0, 0.0, math.pi / 180.0, 0.0, 0.0, 0.0],
    ],
)
@pytest.mark.parametrize("max_steps", [1, 7, 300])
def test_vectorised_rollout_equals_the_scalar_kernel_from_any_start(
    start: list[float], max_steps: int
) -> None:
    rng = np.random.default_rng(3)
    thetas = np.array(dp.THETA_STAR) + rng.normal(0, 1.0, (300, 6))
    s = np.array(start)
    np.testing.assert_array_equal(
        dp._rollout_lanes(thetas, s, max_steps), dp._rollout_batch(thetas, s, max_steps)
    )

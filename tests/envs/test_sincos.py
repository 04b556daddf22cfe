"""The simulator's sine and cosine (``orlcli.envs.sincos``) and the kernels built on it.

The transcription defines the double pole's sin and cos for |x| < 0.855 on every
platform, and libm serves outside; so the scalar and vectorised kernels agree bit for
bit everywhere, and those tests run everywhere. The comparisons with this machine's
``math.sin``/``math.cos`` inside the range only hold where libm is the transcribed
one, glibc's x86-64 FMA build, and are skipped elsewhere.
"""

from __future__ import annotations

import math
import platform

import numpy as np
import pytest
from numba import njit

from orlcli.envs import doublepole as dp
from orlcli.envs import sincos as glibc

EXACT_LIMIT = 0.85546875  # the end of the transcribed range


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
    exact = np.empty(xs.size, dtype=np.bool_)
    for j in range(xs.size):
        ours[j, 0], ours[j, 1], exact[j] = glibc.sincos(xs[j])
        libm[j, 0] = math.sin(xs[j])
        libm[j, 1] = math.cos(xs[j])
    return ours, libm, exact


@njit(cache=True)
def _sin_cos(xs: np.ndarray) -> np.ndarray:
    out = np.empty((xs.size, 2))
    for j in range(xs.size):
        out[j, 0], out[j, 1] = glibc.sin_cos(xs[j])
    return out


def _bits(a: np.ndarray) -> np.ndarray:
    return a.view(np.uint64)


def _assert_equals_libm(xs: np.ndarray) -> None:
    xs = np.concatenate([xs, -xs])
    ours, libm, exact = _both(xs)
    assert exact.mean() > 0.99
    np.testing.assert_array_equal(_bits(ours[exact]), _bits(libm[exact]))


@needs_glibc_fma
def test_transcription_equals_this_machines_libm_on_every_branch_and_row() -> None:
    """The quick check: every table row, its edges, both branch ends, and a random sample."""
    rng = np.random.default_rng(36)
    _assert_equals_libm(
        np.concatenate([glibc.check_arguments(), rng.uniform(-0.86, 0.86, 200_000)])
    )


@pytest.mark.slow
@needs_glibc_fma
def test_transcription_equals_libm_bit_for_bit_on_millions_of_angles() -> None:
    rng = np.random.default_rng(2008)
    _assert_equals_libm(
        np.concatenate(
            [
                rng.uniform(-0.86, 0.86, 4_000_000),  # both sides of the 0.855 end
                rng.uniform(-0.13, 0.13, 2_000_000),  # both sides of the Taylor branch at 0.126
                rng.uniform(-1e-7, 1e-7, 200_000),  # both sides of 2**-27
                np.ldexp(rng.uniform(0.5, 1.0, 100_000), rng.integers(-1074, -20, 100_000)),
                glibc.check_arguments(),
            ]
        )
    )


def test_outside_the_range_is_not_exact() -> None:
    xs = np.array([EXACT_LIMIT, -EXACT_LIMIT, 1.0, -3.0, 1e300, np.inf, -np.inf, np.nan])
    _, _, exact = _both(xs)
    assert not exact.any()
    _, _, exact = _both(np.nextafter(np.array([EXACT_LIMIT, -EXACT_LIMIT]), 0.0))
    assert exact.all()


def test_sin_cos_is_the_transcription_inside_and_libm_outside() -> None:
    rng = np.random.default_rng(5)
    xs = np.concatenate(
        [
            glibc.check_arguments(),
            rng.uniform(-4.0, 4.0, 20_000),
            [EXACT_LIMIT, -EXACT_LIMIT, 1e300, np.inf, -np.inf, np.nan],
        ]
    )
    ours, libm, exact = _both(xs)
    assert 0.1 < exact.mean() < 0.9
    expected = np.where(exact[:, None], ours, libm)
    np.testing.assert_array_equal(_bits(_sin_cos(xs)), _bits(expected))


# --- the kernels ------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _transcription_only(x: float):
    return glibc.sincos(x)


@njit(cache=True, inline="always")
def _libm_only(x: float):
    return math.sin(x), math.cos(x), True


@njit(cache=True)
def _accelerations_with(libm: bool, force, y1, y2, y3, y4, y5):
    if libm:
        return dp._accelerations(_libm_only, force, y1, y2, y3, y4, y5)[:3]
    return dp._accelerations(_transcription_only, force, y1, y2, y3, y4, y5)[:3]


@njit(cache=True)
def _step_with(libm: bool, force, y0, y1, y2, y3, y4, y5):
    exact = True
    for _ in range(dp.SUBSTEPS):
        if libm:
            y0, y1, y2, y3, y4, y5, ok = dp._rk4(_libm_only, force, y0, y1, y2, y3, y4, y5)
        else:
            y0, y1, y2, y3, y4, y5, ok = dp._rk4(_transcription_only, force, y0, y1, y2, y3, y4, y5)
        exact = exact and ok
    return np.array([y0, y1, y2, y3, y4, y5]), exact


def test_the_scalar_kernel_takes_the_transcription_in_range() -> None:
    """Not libm: where a libm differs from the transcription in a last bit, this still holds."""
    rng = np.random.default_rng(9)
    stepped = 0
    for _ in range(300):
        state = rng.uniform(-0.6, 0.6, 6) * [1, 5, 1, 5, 1, 5]
        force = float(rng.uniform(-300, 300))
        assert dp.accelerations(force, *state[1:]) == _accelerations_with(False, force, *state[1:])
        expected, exact = _step_with(False, force, *state)
        if exact:  # every RK4 stage stayed in range
            y = state.copy()
            dp.control_step(force, y)
            np.testing.assert_array_equal(y, expected)
            stepped += 1
    assert stepped > 200


@pytest.mark.parametrize("force", [0.0, 9.0, -250.0])
@pytest.mark.parametrize(
    "state",
    [
        [0.0, 0.0, 0.9, 0.0, -0.9, 0.0],
        [0.1, -0.5, -1.3, 2.0, 2.5, -4.0],
        [0.0, 0.0, 3.0, 0.0, 1.0, 0.0],
    ],
)
def test_a_step_outside_the_range_takes_libm(state: list[float], force: float) -> None:
    """Every angle of these steps is out of range, so the step is libm's alone, bit for bit.

    The branch-free transcription's values there are wrong, so neither kernel may use them.
    """
    y = np.array(state)
    _, libm, exact = _both(np.array([state[2], state[4]]))
    assert not exact.any()
    ours = glibc.sincos(state[2])[:2]
    assert ours != tuple(libm[0])  # the test has teeth: the transcription would differ
    assert dp.accelerations(force, *state[1:]) == _accelerations_with(True, force, *state[1:])
    dp.control_step(force, y)
    np.testing.assert_array_equal(y, _step_with(True, force, *state)[0])
    # the vectorised step marks those lanes and redoes them with the scalar one
    lanes = np.array([state, dp.START_STATE, state, state, dp.START_STATE]).T.copy()
    n = lanes.shape[1]
    width = dp.padded_lanes(n, n + dp.LANE_WIDTH)
    yl = np.zeros((dp.N_STATE, width))
    yl[:, :n] = lanes
    w, z = np.empty_like(yl), np.empty_like(yl)
    forces = np.full(width, force)
    exact_lanes = np.empty(width, dtype=np.bool_)
    dp.step_lanes(n, forces, yl, w, z, exact_lanes)
    assert exact_lanes[:n].tolist() == [False, True, False, False, True]
    for j in range(n):
        np.testing.assert_array_equal(z[:, j], dp.step_scalars(force, *lanes[:, j])[:6])
    np.testing.assert_array_equal(z[:, 0], y)


def _thetas(rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {
        # CMA-ES's candidates near theta*: long episodes, many balance all 1000 steps
        "near theta*": np.array(dp.THETA_STAR) + rng.normal(0, 0.3, (1500, 6)),
        # random search's box: forces of hundreds of newtons, angles far out of range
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
        [0.0, 0.0, 0.9, 0.0, -0.9, 0.0],  # starts outside the transcribed range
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

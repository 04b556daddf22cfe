"""The transcribed glibc ``sincos`` and the vectorised double-pole kernel built on it.

Both are checked against libm itself, bit for bit: ``math.sin``/``math.cos`` for the
transcription, and the scalar kernel (one episode at a time, libm's sine and cosine)
for the vectorised one.
"""

from __future__ import annotations

import math
import platform

import numpy as np
import pytest
from numba import njit

from orlcli.envs import doublepole as dp
from orlcli.envs import sincos as glibc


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


def _bits(a: np.ndarray) -> np.ndarray:
    return a.view(np.uint64)


@needs_glibc_fma
def test_this_machine_takes_the_vectorised_kernel() -> None:
    assert glibc.matches_libm()


@needs_glibc_fma
def test_transcription_equals_libm_bit_for_bit_on_millions_of_angles() -> None:
    rng = np.random.default_rng(2008)
    xs = np.concatenate(
        [
            rng.uniform(-0.86, 0.86, 4_000_000),  # both sides of the 0.855 end
            rng.uniform(-0.13, 0.13, 2_000_000),  # both sides of the Taylor branch at 0.126
            rng.uniform(-1e-7, 1e-7, 200_000),  # both sides of 2**-27
            np.ldexp(rng.uniform(0.5, 1.0, 100_000), rng.integers(-1074, -20, 100_000)),
            glibc.check_arguments(),
        ]
    )
    xs = np.concatenate([xs, -xs])
    ours, libm, exact = _both(xs)
    assert exact.mean() > 0.99
    np.testing.assert_array_equal(_bits(ours[exact]), _bits(libm[exact]))


def test_outside_the_range_is_not_exact() -> None:
    xs = np.array([0.85546875, -0.85546875, 1.0, -3.0, 1e300, np.inf, -np.inf, np.nan])
    _, _, exact = _both(xs)
    assert not exact.any()
    _, _, exact = _both(np.nextafter(np.array([0.85546875, -0.85546875]), 0.0))
    assert exact.all()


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
    expected = dp._rollout_batch(thetas, dp._START, dp.MAX_STEPS)
    np.testing.assert_array_equal(dp._rollout_lanes(thetas, dp._START, dp.MAX_STEPS), expected)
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

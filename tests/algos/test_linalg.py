"""orlcli.algos.linalg: CPU-independent linear algebra and exp.

- Compiled, each function gives the bits of its own source run as plain Python
  (``plain_python``), so the compiled code is the written order of operations and
  nothing the compiler or a library chose for this CPU (plain Python floats have no
  fused multiply-adds and no reordering).
- Its results are numpy's (LAPACK's) up to rounding, on random and ill-conditioned
  inputs: condition 1e12, repeated eigenvalues, rank-deficient designs, fewer rows
  than columns.
- The compiled engines that use it, the batched CMA-ES and the eNAC trial, call no
  BLAS or LAPACK routine (their LLVM code names none of numba's BLAS/LAPACK helpers).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import subprocess
import sys
from collections.abc import Iterator
from fractions import Fraction

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from orlcli.algos import linalg

EPS = np.finfo(np.float64).eps


def exact_fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once, in plain Python (``float`` of a Fraction rounds correctly)."""
    if not all(math.isfinite(v) for v in (a, b, c)):
        return a * b + c
    return float(Fraction(a) * Fraction(b) + Fraction(c))


@contextlib.contextmanager
def plain_python() -> Iterator[None]:
    """Every compiled function of ``linalg`` replaced by its Python source, ``fma`` by
    ``exact_fma``, so that ``linalg.f(...)`` runs as plain Python all the way down.

    Compile first, then enter: nothing may be compiled while the names are swapped.
    """
    saved = {n: f for n, f in vars(linalg).items() if isinstance(f, CPUDispatcher)}
    saved["fma"] = linalg.fma
    try:
        for name, function in saved.items():
            setattr(linalg, name, exact_fma if name == "fma" else function.py_func)
        yield
    finally:
        for name, function in saved.items():
            setattr(linalg, name, function)


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def rotation(rng: np.random.Generator, n: int) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def symmetric(q: np.ndarray, values) -> np.ndarray:
    c = q @ np.diag(values) @ q.T
    return (c + c.T) / 2


def eigh_cases() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    q = rotation(rng, 6)
    return {
        "random": (lambda a: a @ a.T)(rng.standard_normal((6, 6))),
        "separated": symmetric(q, np.linspace(0.5, 2.0, 6) ** 2),
        "condition 1e12": symmetric(rotation(rng, 6), np.logspace(-6, 6, 6)),
        "condition 1e12, clustered": symmetric(q, [1e-12, 1e-12 * (1 + 1e-9), 1, 1, 1, 1]),
        "repeated": symmetric(rotation(rng, 6), [1.0, 1.0, 1.0, 2.0, 2.0, 3.0]),
        "indefinite": symmetric(rotation(rng, 6), [-2.0, -1e-9, 0.0, 0.5, 1.0, 4.0]),
        "pycma's C_0": np.diag(np.exp(1e-4 / 6 * np.arange(6))),
        "identity": np.eye(6),
        "zero": np.zeros((6, 6)),
        "2 x 2": symmetric(rotation(rng, 2), [1e-3, 1.0]),
        "9 x 9": (lambda a: a + a.T)(rng.standard_normal((9, 9))),
    }


# ----------------------------------------------------------------------------- eigh


@pytest.mark.parametrize("case", list(eigh_cases()))
def test_eigh_compiled_is_its_plain_python_bit_for_bit(case: str) -> None:
    c = eigh_cases()[case]
    w, v = linalg.eigh(c)
    batch = np.stack([c, 2 * c, c])
    wb, vb = linalg.eigh_batch(batch)
    with plain_python():
        pw, pv = linalg.eigh(c)
        pwb, pvb = linalg.eigh_batch(batch)
    assert same_bits(w, pw) and same_bits(v, pv)
    assert same_bits(wb, pwb) and same_bits(vb, pvb)
    # a matrix's decomposition does not depend on the batch it is in
    assert same_bits(wb[0], w) and same_bits(vb[0], v) and same_bits(wb[2], w)


def signed(vectors: np.ndarray) -> np.ndarray:
    """Columns signed by linalg's convention: the entry of largest magnitude positive."""
    largest = vectors[np.argmax(np.abs(vectors), axis=0), np.arange(vectors.shape[1])]
    return vectors * np.where(largest < 0, -1.0, 1.0)


@pytest.mark.parametrize("case", list(eigh_cases()))
def test_eigh_is_numpys_up_to_rounding_and_signs(case: str) -> None:
    c = eigh_cases()[case]
    n = len(c)
    w, v = linalg.eigh(c)
    expected_w, expected_v = np.linalg.eigh(c)
    scale = max(np.abs(c).max(), np.finfo(float).tiny)
    assert np.all(np.diff(w) >= 0)
    # eigenvalues to LAPACK's (absolute) accuracy, eps ||C||
    assert np.abs(w - expected_w).max() <= 10 * n * EPS * scale
    # C = B diag(w) B^T with B orthogonal
    assert np.abs(v @ np.diag(w) @ v.T - c).max() <= 10 * n * EPS * scale
    assert np.abs(v.T @ v - np.eye(n)).max() <= 10 * n * EPS
    np.testing.assert_array_equal(v, signed(v))
    # where eigenvalues are well apart, the eigenvectors are numpy's, signs aside
    gaps = np.diff(expected_w) / scale
    if gaps.size and gaps.min() > 1e-2:
        assert np.abs(v - signed(expected_v)).max() <= 1e-12


def test_eigh_reads_the_lower_triangle_as_numpy_does() -> None:
    c = eigh_cases()["separated"]
    skewed = np.tril(c) + np.triu(np.full_like(c, 9.0), 1)
    w, v = linalg.eigh(skewed)
    assert same_bits(w, linalg.eigh(c)[0]) and same_bits(v, linalg.eigh(c)[1])


def test_eigh_of_pycmas_initial_covariance_is_its_diagonal() -> None:
    """No rotation for a diagonal C: B = I and D^2 = diag(C) exactly, as pycma starts."""
    c = eigh_cases()["pycma's C_0"]
    w, v = linalg.eigh(c)
    np.testing.assert_array_equal(w, np.diag(c))
    np.testing.assert_array_equal(v, np.eye(6))


# ----------------------------------------------------------------------------- products


def product_inputs(rng: np.random.Generator):
    m = rng.standard_normal((4, 6, 6)) * 10.0 ** rng.integers(-8, 8, (4, 6, 6))
    x = rng.standard_normal((4, 5, 6))
    w = rng.random(5)
    return m, x, w


def products(m, x, w) -> dict[str, np.ndarray]:
    return {
        "matvec": linalg.matvec(m[0], x[0, 0]),
        "matvec_t": linalg.matvec_t(m[1], x[1, 2]),
        "matvec_batch": linalg.matvec_batch(m, x),
        "matvec_t_batch": linalg.matvec_t_batch(m, x),
        "weighted_sum_batch": linalg.weighted_sum_batch(w, x),
        "weighted_outer_sum_batch": linalg.weighted_outer_sum_batch(w, x),
        "squared_norms": linalg.squared_norms(x[:, 0]),
        "scaled_gram": linalg.scaled_gram(m[2], np.abs(x[2, 1])),
    }


def test_products_compiled_are_their_plain_python_bit_for_bit() -> None:
    m, x, w = product_inputs(np.random.default_rng(1))
    compiled = products(m, x, w)
    with plain_python():
        plain = products(m, x, w)
    for name, value in compiled.items():
        assert same_bits(value, plain[name]), name


def test_products_are_numpys() -> None:
    m, x, w = product_inputs(np.random.default_rng(2))
    got = products(m, x, w)
    expected = {
        "matvec": m[0] @ x[0, 0],
        "matvec_t": m[1].T @ x[1, 2],
        "matvec_batch": np.einsum("rij,rkj->rki", m, x),
        "matvec_t_batch": np.einsum("rji,rkj->rki", m, x),
        "weighted_sum_batch": np.einsum("k,rki->ri", w, x),
        "weighted_outer_sum_batch": np.einsum("k,rki,rkj->rij", w, x, x),
        "squared_norms": (x[:, 0] ** 2).sum(axis=1),
        "scaled_gram": m[2] @ np.diag(np.abs(x[2, 1])) @ m[2].T,
    }
    for name, value in expected.items():
        # each entry to eps times the sum of its terms' magnitudes
        bound = {
            "matvec": np.abs(m[0]) @ np.abs(x[0, 0]),
            "matvec_t": np.abs(m[1]).T @ np.abs(x[1, 2]),
            "matvec_batch": np.einsum("rij,rkj->rki", np.abs(m), np.abs(x)),
            "matvec_t_batch": np.einsum("rji,rkj->rki", np.abs(m), np.abs(x)),
            "weighted_sum_batch": np.einsum("k,rki->ri", w, np.abs(x)),
            "weighted_outer_sum_batch": np.einsum("k,rki,rkj->rij", w, np.abs(x), np.abs(x)),
            "squared_norms": value,
            "scaled_gram": np.abs(m[2]) @ np.diag(np.abs(x[2, 1])) @ np.abs(m[2]).T,
        }[name]
        assert np.all(np.abs(got[name] - value) <= 16 * EPS * bound), name


# ----------------------------------------------------------------------------- lstsq


def episode_designs(rows: tuple[int, ...], cases: int, seed: int):
    """eNAC regressions, (design [grad sums, 1], returns), from double-pole episodes;
    every fourth one has two equal columns, every fourth constant returns, every fourth
    a zero column."""
    from orlcli.envs import doublepole

    rng = np.random.default_rng(seed)
    out = []
    for episodes in rows:
        for sigma in (0.1, 1.0, 10.0, 100.0):
            for k in range(cases):
                theta = rng.normal(0.0, 5.0, 6)
                noise = rng.standard_normal((episodes, doublepole.MAX_STEPS))
                steps, grads = doublepole.stochastic_episodes(theta, sigma, noise)
                design = np.hstack([grads, np.ones((episodes, 1))])
                returns = steps.astype(np.float64)
                if k % 4 == 1:
                    design[:, 2] = design[:, 1]
                if k % 4 == 2:
                    returns[:] = returns[0]
                if k % 4 == 3:
                    design[:, 3] = 0.0
                out.append((design, returns))
    return out


def lstsq_cases() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(11)
    a = rng.standard_normal((30, 8))
    ill = a * np.logspace(0, 12, 8)  # condition about 1e12
    duplicate = a.copy()
    duplicate[:, 5] = duplicate[:, 4]
    low_rank = rng.standard_normal((20, 3)) @ rng.standard_normal((3, 8))
    cases = {
        "random": (a, rng.standard_normal(30)),
        "consistent": (a, a @ rng.standard_normal(8)),
        "condition 1e12": (ill, rng.standard_normal(30)),
        "two equal columns": (duplicate, rng.standard_normal(30)),
        "rank 3": (low_rank, rng.standard_normal(20)),
        "8 rows": (a[:8], rng.standard_normal(8)),
        "7 rows": (a[:7], rng.standard_normal(7)),
        "3 rows": (a[:3], rng.standard_normal(3)),
        "1 row": (a[:1], rng.standard_normal(1)),
        "huge": (a * 1e200, rng.standard_normal(30) * 1e-200),
    }
    for k, (design, returns) in enumerate(episode_designs((8, 12, 5), 4, seed=5)):
        cases[f"episodes {k}"] = (design, returns)
    return cases


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return linalg.lstsq(a, b, linalg.default_rcond(*a.shape))


@pytest.mark.parametrize("case", list(lstsq_cases()))
def test_lstsq_compiled_is_its_plain_python_bit_for_bit(case: str) -> None:
    a, b = lstsq_cases()[case]
    compiled = solve(a, b)
    with plain_python():
        plain = solve(a, b)
    assert same_bits(compiled, plain)


def assert_lstsq_is_numpys(a: np.ndarray, b: np.ndarray, rcond: float | None = None) -> None:
    """Equal to eps times the condition of the kept part of a (with a margin)."""
    expected, _, _, sv = np.linalg.lstsq(a, b, rcond=rcond)
    cut = (EPS * max(a.shape) if rcond is None else rcond) * sv[0]
    got = linalg.lstsq(a, b, linalg.default_rcond(*a.shape) if rcond is None else rcond)
    kept = sv[sv > cut]
    condition = kept[0] / kept[-1]
    scale = np.abs(expected).max()
    assert np.abs(got - expected).max() <= 200 * EPS * condition * scale


@pytest.mark.parametrize("case", list(lstsq_cases()))
def test_lstsq_is_numpys(case: str) -> None:
    assert_lstsq_is_numpys(*lstsq_cases()[case])


def test_lstsq_is_numpys_on_the_enac_regressions() -> None:
    """720 regressions of double-pole episodes, 5 to 30 of them: full rank, two equal
    columns, constant returns, a zero column."""
    cases = episode_designs((5, 7, 8, 12, 30), 36, seed=3)
    assert len(cases) == 720
    for a, b in cases:
        assert_lstsq_is_numpys(a, b)


def test_lstsq_drops_singular_values_at_rcond_as_numpy() -> None:
    rng = np.random.default_rng(4)
    u, v = rotation(rng, 12)[:, :8], rotation(rng, 8)
    a = u @ np.diag([1.0, 0.5, 0.1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-9]) @ v.T
    b = rng.standard_normal(12)
    for rcond in (0.2, 5e-3, 5e-4, 1e-8, 1e-12):
        assert_lstsq_is_numpys(a, b, rcond)
    # nothing is kept below the largest: the solution of the rank-1 part
    top = linalg.lstsq(a, b, 0.9)
    expected = np.linalg.lstsq(a, b, rcond=0.9)[0]
    np.testing.assert_allclose(top, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_lstsq_special_inputs() -> None:
    a, b = lstsq_cases()["random"]
    rcond = linalg.default_rcond(*a.shape)
    assert rcond == EPS * 30
    np.testing.assert_array_equal(linalg.lstsq(np.zeros((30, 8)), b, rcond), np.zeros(8))
    np.testing.assert_array_equal(linalg.lstsq(a, np.zeros(30), rcond), np.zeros(8))
    broken = a.copy()
    broken[3, 4] = np.nan
    assert np.all(np.isnan(linalg.lstsq(broken, b, rcond)))
    broken[3, 4] = np.inf
    assert np.all(np.isnan(linalg.lstsq(broken, b, rcond)))
    # powers of two scale the solution exactly
    assert same_bits(linalg.lstsq(a * 2.0**-40, b * 2.0**7, rcond), solve(a, b) * 2.0**47)


# ----------------------------------------------------------------------------- exp, powi


def exp_arguments() -> np.ndarray:
    rng = np.random.default_rng(9)
    special = [0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, -1e-300, 709.78, 709.79, -745.0, -745.2,
               -708.5, -730.0, math.log(2), 0.2 + 0.55 / 1.55, np.inf, -np.inf, np.nan]  # fmt: skip
    return np.concatenate(
        [special, rng.uniform(-1, 1, 1500), rng.uniform(-745, 710, 1500), 1e-4 / 6 * np.arange(6)]
    )


def test_exp_compiled_is_its_plain_python_bit_for_bit() -> None:
    x = exp_arguments()
    compiled = linalg.exp_array(x)
    pairs = [(v, k) for v in (0.7, 1.3, -2.5) for k in (0, 1, 2, 7, 64, 1001, -3)]
    powers = [linalg.powi(v, k) for v, k in pairs]
    with plain_python():
        plain = linalg.exp_array(x)
        plain_powers = [linalg.powi(v, k) for v, k in pairs]
    assert same_bits(compiled, plain)
    assert same_bits(powers, plain_powers)
    assert same_bits([linalg.exp(v) for v in x[:200]], compiled[:200])


def libm_exp(x: float) -> float:
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


def test_exp_is_libms_to_an_ulp() -> None:
    x = exp_arguments()
    got = linalg.exp_array(x)
    expected = np.array([libm_exp(v) for v in x])
    finite = np.isfinite(expected) & (expected > 0)
    ulps = np.abs(got[finite] - expected[finite]) / np.spacing(expected[finite])
    assert ulps.max() <= 1.0
    assert np.mean(got[finite] == expected[finite]) > 0.98
    assert linalg.exp(0.0) == 1.0 and linalg.exp(-0.0) == 1.0
    assert linalg.exp(np.inf) == np.inf and linalg.exp(-np.inf) == 0.0
    assert math.isnan(linalg.exp(np.nan))
    assert linalg.exp(710.0) == np.inf and linalg.exp(-746.0) == 0.0
    assert linalg.exp(-745.0) == 5e-324  # the smallest subnormal


def test_powi_is_repeated_multiplication_to_rounding() -> None:
    for x in (0.7, 1.0 - 0.44, 1.3, -2.5):
        for k in (0, 1, 2, 3, 10, 100, 701):
            assert linalg.powi(x, k) == pytest.approx(x**k, rel=1e-13, abs=1e-300)
            assert linalg.powi(x, -k) == pytest.approx(x**-k, rel=1e-13)
    np.testing.assert_array_equal(
        linalg.powi_array(0.5, np.arange(5)), [linalg.powi(0.5, k) for k in range(5)]
    )


# ----------------------------------------------------------------------------- no BLAS/LAPACK

#: Run in a fresh process with an empty numba cache (numba cannot show the LLVM code of
#: a function loaded from its cache): compile the engines, then list, for every compiled
#: signature of every function of the modules, the BLAS/LAPACK helpers its code names.
_PROBE = r"""
import json, re, sys
import numpy as np
import numba.np.linalg
from numba import njit
from numba.core.registry import CPUDispatcher

# every helper numba's linear algebra declares (numba_xxgemm, numba_ez_gelsd, ...)
source = open(numba.np.linalg.__file__, encoding="utf-8").read()
helpers = sorted(set(re.findall(r'"(numba_[A-Za-z0-9_]+)"', source)))


def named(dispatcher):
    out = {}
    for signature in dispatcher.signatures:
        text = dispatcher.inspect_llvm(signature)
        out[str(signature)] = [h for h in helpers if re.search("@" + re.escape(h) + r"\b", text)]
    return out


@njit
def uses_dot(a, b):
    return np.dot(a, b)


@njit
def uses_lstsq(a, b):
    return np.linalg.lstsq(a, b)[0]


uses_dot(np.ones((3, 3)), np.ones(3))
uses_lstsq(np.ones((4, 3)), np.ones(4))

from orlcli.algos import batch_cmaes, enac, enac_kernel, linalg

rotation = np.linalg.qr(np.random.default_rng(0).standard_normal((6, 6)))[0]
weights = 1e14 ** (np.arange(6) / 5)
seeds = [11, 12, 13]
batch = batch_cmaes.BatchCMAES(
    np.full(6, 1.0), 1.0, [np.random.default_rng(s) for s in seeds], bound=2.5,
    max_redraws=2, popsize=6,
)
for t, seed in enumerate(seeds):  # a start with separated eigenvalues, as test_batch_cmaes's
    q = np.linalg.qr(np.random.default_rng(seed).standard_normal((6, 6)))[0]
    batch.C[t] = q @ np.diag(np.linspace(0.5, 2.0, 6) ** 2) @ q.T
    batch.stale[t] = True
for _ in range(950):  # redraws, clipped candidates, the transform
    x = batch.ask()
    batch.tell((weights * (x @ rotation.T) ** 2).sum(axis=-1))
assert batch.fallbacks.min() > 0 and batch.transformed.any()
for vectorised in (True, False):
    enac_kernel.run_enac_trial(
        np.zeros(6), 10.0, 0.01, 8, 60, np.random.default_rng(0), vectorised=vectorised
    )
enac.natural_gradient(np.random.default_rng(1).standard_normal((8, 7)), np.arange(8.0))
linalg.eigh(np.eye(6))  # the batch's repair of a non-positive eigenvalue uses it

report = {"helpers": helpers, "dot": named(uses_dot), "lstsq": named(uses_lstsq)}
for module in (linalg, enac_kernel):
    for name, function in vars(module).items():
        if isinstance(function, CPUDispatcher) and function.__module__ == module.__name__:
            report[module.__name__ + "." + name] = named(function)
json.dump(report, sys.stdout)
"""


@pytest.mark.slow
def test_the_compiled_engines_call_no_blas_or_lapack(tmp_path) -> None:
    """The batched CMA-ES's kernels (linalg's) and the eNAC trial, compiled afresh: the
    LLVM code of none names a BLAS/LAPACK helper of numba/np/linalg.py."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    done = subprocess.run(
        [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout)
    helpers = report.pop("helpers")
    # the list is read from numba, not written here: it holds the ones we know of
    known = {"numba_xxgemm", "numba_xxgemv", "numba_xxdot", "numba_xgesv", "numba_ez_gelsd"}
    assert known <= set(helpers) and "numba_ez_xxxevd" in helpers
    # and the inspection finds them where they are called
    dot, lstsq = report.pop("dot"), report.pop("lstsq")
    assert any("numba_xxgemv" in h or "numba_xxdot" in h for h in dot.values())
    assert any("numba_ez_gelsd" in h for h in lstsq.values())
    for engine in (
        "orlcli.algos.linalg.eigh",
        "orlcli.algos.linalg.eigh_batch",
        "orlcli.algos.linalg.matvec_batch",
        "orlcli.algos.linalg.matvec_t_batch",
        "orlcli.algos.linalg.weighted_outer_sum_batch",
        "orlcli.algos.linalg.scaled_gram",
        "orlcli.algos.linalg.exp_array",
        "orlcli.algos.linalg.lstsq",
        "orlcli.algos.enac_kernel._trial",
    ):
        assert report[engine], f"{engine} was not compiled"
    called = {f"{name}{sig}": h for name, sigs in report.items() for sig, h in sigs.items() if h}
    assert called == {}

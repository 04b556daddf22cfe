"""Linear algebra and ``exp`` with a fixed order of operations: the same bits on every CPU.

numpy's linear algebra calls BLAS and LAPACK (OpenBLAS), which pick their kernels for
the processor they run on, and numba's ``np.dot``, ``@`` and ``np.linalg`` call the
same libraries: a product or a decomposition rounds differently on another CPU. numpy's
``exp`` has its own SIMD code on AVX-512 processors and calls libm elsewhere. The
double pole is chaotic, so one last bit is enough to make a CMA-ES or eNAC trial
another trial. The functions here are loops compiled by numba, in a fixed order, on
IEEE-754 operations that are correctly rounded on every processor: +, -, *, /, sqrt
and ``fma`` (LLVM's intrinsic, ``orlcli.envs.sincos.fma``). Without ``fastmath``
LLVM neither reorders a sum nor fuses a product into an addition, so the compiled
code computes what the Python source says, operation for operation.

- ``eigh`` and ``eigh_batch``: the eigenvalues (ascending, as ``np.linalg.eigh``) and
  orthonormal eigenvectors of small symmetric matrices, by cyclic Jacobi rotations.
  Each eigenvector's sign is fixed: its entry of largest magnitude (the first of
  equal magnitudes) is positive.
- ``matvec``, ``matvec_t``, ``matvec_batch``, ``matvec_t_batch``,
  ``weighted_sum_batch``, ``weighted_outer_sum_batch``, ``squared_norms`` and
  ``scaled_gram``: the products of the batched CMA-ES, each sum taken in index order.
- ``lstsq``: ``np.linalg.lstsq``'s solution (minimum norm, singular values at most
  ``rcond`` times the largest dropped) by a one-sided Jacobi SVD; ``default_rcond``
  is numpy's default cut-off.
- ``exp``, ``exp_array``, ``powi`` and ``powi_array``: e^x from a polynomial with
  fma, and x^k for an integer k by repeated squaring.

Every function also runs as plain Python (``.py_func``) with the same results, once
``fma`` is an exact Python one (tests/algos/test_linalg.py does so).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from orlcli.envs.sincos import fma

_EPS = 2.220446049250313e-16  # 2^-52, the spacing of doubles at 1
#: Sweeps after which the Jacobi methods stop even if not every pair is settled; they
#: converge quadratically, and 6 x 6 or 8-column problems settle within about 10.
_MAX_SWEEPS = 60
#: Above this |x|, x * x + 1 overflows; 1 / (2 x) is then the rotation's tangent.
_HUGE = 1e153


@njit(cache=True, inline="always")
def _tangent(zeta: float) -> float:
    """The smaller root t of t^2 + 2 zeta t - 1 = 0: the tangent of a Jacobi rotation."""
    if abs(zeta) > _HUGE:
        return 0.5 / zeta
    t = 1.0 / (abs(zeta) + math.sqrt(zeta * zeta + 1.0))
    return -t if zeta < 0.0 else t


# ----------------------------------------------------------------------------- eigh


@njit(cache=True)
def _jacobi(a: np.ndarray, w: np.ndarray, v: np.ndarray) -> None:
    """Eigenvalues into ``w`` and eigenvectors into the columns of ``v`` of the symmetric
    ``a`` (overwritten), sorted and signed as ``eigh`` says.

    Cyclic Jacobi: sweeps over the pairs (p, q), p < q, row by row; the rotation that
    zeroes a[p, q] is skipped when |a[p, q]| <= eps sqrt(|a[p, p]|) sqrt(|a[q, q]|)
    (the relative criterion of Demmel and Veselic, which keeps small eigenvalues of
    an ill-conditioned positive definite matrix accurate to their own size), and the
    sweeps end at the first one without a rotation.
    """
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            v[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(_MAX_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = a[p, q]
                app = a[p, p]
                aqq = a[q, q]
                if abs(apq) <= _EPS * math.sqrt(abs(app)) * math.sqrt(abs(aqq)):
                    continue
                rotated = True
                t = _tangent((aqq - app) / (2.0 * apq))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                a[p, p] = app - t * apq
                a[q, q] = aqq + t * apq
                a[p, q] = 0.0
                a[q, p] = 0.0
                for r in range(n):
                    if r != p and r != q:
                        arp = a[r, p]
                        arq = a[r, q]
                        a[r, p] = c * arp - s * arq
                        a[p, r] = a[r, p]
                        a[r, q] = s * arp + c * arq
                        a[q, r] = a[r, q]
                for r in range(n):
                    vrp = v[r, p]
                    vrq = v[r, q]
                    v[r, p] = c * vrp - s * vrq
                    v[r, q] = s * vrp + c * vrq
        if not rotated:
            break
    for i in range(n):
        w[i] = a[i, i]
    for i in range(1, n):  # insertion sort: equal eigenvalues keep their order
        j = i
        while j > 0 and w[j - 1] > w[j]:
            w[j - 1], w[j] = w[j], w[j - 1]
            for r in range(n):
                v[r, j - 1], v[r, j] = v[r, j], v[r, j - 1]
            j -= 1
    for j in range(n):
        k = 0
        for r in range(1, n):
            if abs(v[r, j]) > abs(v[k, j]):
                k = r
        if v[k, j] < 0.0:
            for r in range(n):
                v[r, j] = -v[r, j]


@njit(cache=True)
def eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w, v) of the symmetric (n, n) ``a``, as ``np.linalg.eigh``: w ascending, a v[:, i]
    = w[i] v[:, i]; only the lower triangle is read. v[:, i]'s entry of largest
    magnitude (the first of equal ones) is positive."""
    n = a.shape[0]
    work = np.empty((n, n))
    for i in range(n):
        for j in range(i + 1):
            work[i, j] = a[i, j]
            work[j, i] = a[i, j]
    w = np.empty(n)
    v = np.empty((n, n))
    _jacobi(work, w, v)
    return w, v


@njit(cache=True)
def eigh_batch(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``eigh`` of each matrix of ``a`` (R, n, n): w (R, n), v (R, n, n)."""
    count, n = a.shape[0], a.shape[1]
    work = np.empty((n, n))
    w = np.empty((count, n))
    v = np.empty((count, n, n))
    for k in range(count):
        for i in range(n):
            for j in range(i + 1):
                work[i, j] = a[k, i, j]
                work[j, i] = a[k, i, j]
        _jacobi(work, w[k], v[k])
    return w, v


# ----------------------------------------------------------------------------- products


@njit(cache=True)
def matvec(m: np.ndarray, x: np.ndarray) -> np.ndarray:
    """m @ x for (n, p) and (p,)."""
    n, p = m.shape
    out = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(p):
            acc += m[i, j] * x[j]
        out[i] = acc
    return out


@njit(cache=True)
def matvec_t(m: np.ndarray, x: np.ndarray) -> np.ndarray:
    """m.T @ x for (p, n) and (p,)."""
    p, n = m.shape
    out = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(p):
            acc += m[j, i] * x[j]
        out[i] = acc
    return out


@njit(cache=True)
def matvec_batch(m: np.ndarray, x: np.ndarray) -> np.ndarray:
    """m[r] @ x[r, k] for (R, n, p) and (R, K, p): (R, K, n)."""
    count, n, p = m.shape
    vectors = x.shape[1]
    out = np.empty((count, vectors, n))
    for r in range(count):
        for k in range(vectors):
            for i in range(n):
                acc = 0.0
                for j in range(p):
                    acc += m[r, i, j] * x[r, k, j]
                out[r, k, i] = acc
    return out


@njit(cache=True)
def matvec_t_batch(m: np.ndarray, x: np.ndarray) -> np.ndarray:
    """m[r].T @ x[r, k] for (R, p, n) and (R, K, p): (R, K, n)."""
    count, p, n = m.shape
    vectors = x.shape[1]
    out = np.empty((count, vectors, n))
    for r in range(count):
        for k in range(vectors):
            for i in range(n):
                acc = 0.0
                for j in range(p):
                    acc += m[r, j, i] * x[r, k, j]
                out[r, k, i] = acc
    return out


@njit(cache=True)
def weighted_sum_batch(weights: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sum_k weights[k] x[r, k] for (K,) and (R, K, n): (R, n)."""
    count, vectors, n = x.shape
    out = np.empty((count, n))
    for r in range(count):
        for i in range(n):
            acc = 0.0
            for k in range(vectors):
                acc += weights[k] * x[r, k, i]
            out[r, i] = acc
    return out


@njit(cache=True)
def weighted_outer_sum_batch(weights: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sum_k (weights[k] x[r, k]) x[r, k]^T for (K,) and (R, K, n): (R, n, n)."""
    count, vectors, n = x.shape
    out = np.empty((count, n, n))
    for r in range(count):
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for k in range(vectors):
                    acc += weights[k] * x[r, k, i] * x[r, k, j]
                out[r, i, j] = acc
    return out


@njit(cache=True)
def squared_norms(x: np.ndarray) -> np.ndarray:
    """sum_i x[r, i]^2 for (R, n): (R,)."""
    count, n = x.shape
    out = np.empty(count)
    for r in range(count):
        acc = 0.0
        for i in range(n):
            acc += x[r, i] * x[r, i]
        out[r] = acc
    return out


@njit(cache=True)
def scaled_gram(b: np.ndarray, d: np.ndarray) -> np.ndarray:
    """b diag(d) b^T for (n, p) and (p,): entry (i, j) is sum_k (b[i, k] d[k]) b[j, k]."""
    n, p = b.shape
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(p):
                acc += b[i, k] * d[k] * b[j, k]
            out[i, j] = acc
    return out


# ----------------------------------------------------------------------------- lstsq


@njit(cache=True)
def default_rcond(rows: int, cols: int) -> float:
    """numpy's default cut-off of ``lstsq`` (``rcond=None``): eps * max(rows, cols)."""
    return _EPS * max(rows, cols)


@njit(cache=True)
def lstsq(a: np.ndarray, b: np.ndarray, rcond: float) -> np.ndarray:
    """The x of ``np.linalg.lstsq(a, b, rcond)`` for (m, n) ``a`` and (m,) ``b``, any m.

    The minimum-norm least-squares solution, singular values at most ``rcond`` times
    the largest treated as zero (a negative ``rcond`` means eps, as LAPACK's). A zero
    ``a`` or ``b`` gives zeros; a NaN or infinite entry gives NaNs.

    One-sided Jacobi (Hestenes): rotations of pairs of columns (p, q), p < q, row by
    row, make the columns of ``a V`` orthogonal, their norms the singular values;
    a rotation is skipped when |a_p . a_q| <= m eps |a_p| |a_q|, or when a column is
    shorter than eps ||a||_F (a singular value at rounding level, below numpy's
    default cut), and the sweeps end at the first one without a rotation. Then
    x = sum_j V[:, j] (a_j . b) / |a_j|^2 over the kept columns j. ``a`` and ``b`` are
    first scaled by powers of two (exactly) so that no square overflows.
    """
    m, n = a.shape
    x = np.zeros(n)
    a_max = 0.0
    b_max = 0.0
    finite = True
    for i in range(m):
        for j in range(n):
            finite = finite and math.isfinite(a[i, j])
            a_max = max(a_max, abs(a[i, j]))
        finite = finite and math.isfinite(b[i])
        b_max = max(b_max, abs(b[i]))
    if not finite:
        x[:] = np.nan
        return x
    if a_max == 0.0 or b_max == 0.0:
        return x
    a_exp = math.frexp(a_max)[1]
    b_exp = math.frexp(b_max)[1]
    u = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            u[i, j] = math.ldexp(a[i, j], -a_exp)
    y = np.empty(m)
    for i in range(m):
        y[i] = math.ldexp(b[i], -b_exp)
    v = np.zeros((n, n))
    for j in range(n):
        v[j, j] = 1.0
    frobenius2 = 0.0
    for i in range(m):
        for j in range(n):
            frobenius2 += u[i, j] * u[i, j]
    # a column this short has a singular value at rounding level, below any default cut:
    # rotating it further only shrinks it towards underflow
    negligible = _EPS * _EPS * frobenius2
    tol = m * _EPS
    for _sweep in range(_MAX_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(m):
                    alpha += u[i, p] * u[i, p]
                    beta += u[i, q] * u[i, q]
                    gamma += u[i, p] * u[i, q]
                if alpha <= negligible or beta <= negligible:
                    continue
                if abs(gamma) <= tol * math.sqrt(alpha) * math.sqrt(beta):
                    continue
                t = _tangent((beta - alpha) / (2.0 * gamma))
                if t == 0.0:  # the rotation would change nothing
                    continue
                rotated = True
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for i in range(m):
                    up = u[i, p]
                    uq = u[i, q]
                    u[i, p] = c * up - s * uq
                    u[i, q] = s * up + c * uq
                for i in range(n):
                    vp = v[i, p]
                    vq = v[i, q]
                    v[i, p] = c * vp - s * vq
                    v[i, q] = s * vp + c * vq
        if not rotated:
            break
    norm2 = np.empty(n)
    s_max = 0.0
    for j in range(n):
        acc = 0.0
        for i in range(m):
            acc += u[i, j] * u[i, j]
        norm2[j] = acc
        s_max = max(s_max, math.sqrt(acc))
    cut = (rcond if rcond >= 0.0 else _EPS) * s_max
    for j in range(n):
        if math.sqrt(norm2[j]) > cut:
            acc = 0.0
            for i in range(m):
                acc += u[i, j] * y[i]
            coefficient = acc / norm2[j]
            for k in range(n):
                x[k] += v[k, j] * coefficient
    for k in range(n):
        x[k] = math.ldexp(x[k], b_exp - a_exp)
    return x


# ----------------------------------------------------------------------------- exp

_INV_LN2 = 1.4426950408889634  # 1 / ln 2
# ln 2 = _LN2_HI + _LN2_LO (fdlibm's split): _LN2_HI has 32 significant bits, so
# k * _LN2_HI is exact for |k| < 2^21 and x - k * _LN2_HI is exact near k ln 2
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_OVERFLOW = 709.782712893384  # above: e^x is beyond the largest double
_UNDERFLOW = -745.1332191019412  # below: e^x rounds to 0
# 1 / k! for k = 2..13: the Taylor polynomial of e^r on |r| <= ln(2) / 2, whose
# remainder r^14 / 14! is below 5e-18
_C2 = 0.5
_C3 = 1.0 / 6.0
_C4 = 1.0 / 24.0
_C5 = 1.0 / 120.0
_C6 = 1.0 / 720.0
_C7 = 1.0 / 5040.0
_C8 = 1.0 / 40320.0
_C9 = 1.0 / 362880.0
_C10 = 1.0 / 3628800.0
_C11 = 1.0 / 39916800.0
_C12 = 1.0 / 479001600.0
_C13 = 1.0 / 6227020800.0


@njit(cache=True)
def exp(x: float) -> float:
    """e^x from IEEE operations alone: below 0.75 ulp from the exact value where tested
    (libm's is correctly rounded in all but rare cases; the two agree on about 99%).

    x = k ln 2 + r with |r| <= ln(2) / 2 (Cody and Waite's two-part ln 2, and the bits
    the rounding of r lost kept aside), e^r = 1 + r + r^2 p(r) with p the Taylor
    polynomial by Horner's rule in fma and the last sum compensated, then scaled by 2^k.
    """
    if x != x:
        return x
    if x > _OVERFLOW:
        return math.inf
    if x < _UNDERFLOW:
        return 0.0
    k = math.floor(x * _INV_LN2 + 0.5)
    r_hi = x - k * _LN2_HI
    r = r_hi - k * _LN2_LO
    dr = (r_hi - r) - k * _LN2_LO  # what rounding r lost: e^(r + dr) = e^r (1 + dr)
    p = fma(r, _C13, _C12)
    p = fma(r, p, _C11)
    p = fma(r, p, _C10)
    p = fma(r, p, _C9)
    p = fma(r, p, _C8)
    p = fma(r, p, _C7)
    p = fma(r, p, _C6)
    p = fma(r, p, _C5)
    p = fma(r, p, _C4)
    p = fma(r, p, _C3)
    p = fma(r, p, _C2)
    one = 1.0 + r
    tail = fma(dr, one, (1.0 - one) + r)  # (1 - one) + r: the rounding error of one, exactly
    return math.ldexp(one + fma(r * r, p, tail), k)


@njit(cache=True)
def exp_array(x: np.ndarray) -> np.ndarray:
    """``exp`` of each entry of the 1-d ``x``."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = exp(x[i])
    return out


@njit(cache=True)
def powi(x: float, k: int) -> float:
    """x^k for an integer k, by repeated squaring (x^-k is 1 / x^k)."""
    e = -k if k < 0 else k
    result = 1.0
    base = x
    while e > 0:
        if e & 1:
            result *= base
        base *= base
        e >>= 1
    return 1.0 / result if k < 0 else result


@njit(cache=True)
def powi_array(x: float, k: np.ndarray) -> np.ndarray:
    """``powi(x, k[i])`` for each integer of the 1-d ``k``."""
    out = np.empty(k.shape[0])
    for i in range(k.shape[0]):
        out[i] = powi(x, k[i])
    return out

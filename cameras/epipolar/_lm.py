"""The compiled Levenberg-Marquardt loop of :func:`cameras.epipolar.refine_sampson` (Numba, no Python per iterate)."""

from __future__ import annotations

from math import cos, isfinite, sin, sqrt
from typing import Any

import numba
import numpy as np

__all__ = ["as_kernel_array", "lm_sampson"]


def _jit(func: Any) -> Any:
    """``numba.njit`` with the machine code cached (``__pycache__`` beside the source, else Numba's user-wide cache
    or ``NUMBA_CACHE_DIR``): only the first call on a machine compiles. Where no cache location is writable (a
    read-only install without a home), it compiles in memory in each process instead of failing the import."""
    try:
        return numba.njit(cache=True, nogil=True)(func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(nogil=True)(func)


def as_kernel_array(x: Any) -> np.ndarray:
    """``x`` as the kernels take every array: float64, C-contiguous and writable (a copy only where it is not).
    Numba compiles one machine code per argument type, and a read-only or strided array is another type: it would
    compile again (seconds) in the middle of a call."""
    return np.require(x, dtype=np.float64, requirements=["C", "W"])


# every array argument is as_kernel_array makes it (refine_sampson and relpose do)


@_jit
def _fundamental(P0: np.ndarray, P1: np.ndarray, R: np.ndarray, t: np.ndarray, F: np.ndarray) -> None:
    """``F = P0^T [[[s]x Q, Q], [Q, 0]] P1`` with ``Q = R^T``, ``s = -Q t`` (as ``refine._pose_fundamentals``)."""
    W = np.zeros((6, 6))
    s0 = -(R[0, 0] * t[0] + R[1, 0] * t[1] + R[2, 0] * t[2])
    s1 = -(R[0, 1] * t[0] + R[1, 1] * t[1] + R[2, 1] * t[2])
    s2 = -(R[0, 2] * t[0] + R[1, 2] * t[1] + R[2, 2] * t[2])
    for j in range(3):
        q0, q1, q2 = R[j, 0], R[j, 1], R[j, 2]  # column j of Q
        W[0, j] = -s2 * q1 + s1 * q2
        W[1, j] = s2 * q0 - s0 * q2
        W[2, j] = -s1 * q0 + s0 * q1
        for i in range(3):
            W[i, 3 + j] = R[j, i]
            W[3 + i, j] = R[j, i]
    WP = np.zeros((6, 6))  # W P1, then P0^T (W P1): loops (a matrix product's BLAS binding compiles for seconds)
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for k in range(6):
                acc += W[i, k] * P1[k, j]
            WP[i, j] = acc
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for k in range(6):
                acc += P0[k, i] * WP[k, j]
            F[i, j] = acc


@_jit
def _matmul3(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` of two 3 x 3 matrices."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@_jit
def _solve(M: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, bool]:
    """``M x = b`` for a 6 x 6 ``M`` by Gaussian elimination with partial pivoting (LAPACK's ``gesv``):
    ``(x, True)``, or ``(b, False)`` when ``M`` is singular or not finite."""
    n = 6
    A = M.copy()
    x = b.copy()
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if not (abs(A[p, c]) > 0.0) or not isfinite(A[p, c]):
            return b, False
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            x[c], x[p] = x[p], x[c]
        for i in range(c + 1, n):
            f = A[i, c] / A[c, c]
            for j in range(c, n):
                A[i, j] -= f * A[c, j]
            x[i] -= f * x[c]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * x[j]
        x[i] = acc / A[i, i]
    for i in range(n):
        if not isfinite(x[i]):
            return b, False
    return x, True


@_jit
def _residuals(F: np.ndarray, L0: np.ndarray, u0: np.ndarray, L1: np.ndarray, u1: np.ndarray, sw: np.ndarray,
               symmetric: bool, out: np.ndarray) -> None:
    """Signed (symmetric) Sampson distances of the matches under ``F``, times ``sw``, into ``out``."""
    for i in range(L0.shape[0]):
        a0 = a1 = a2 = a3 = a4 = a5 = 0.0  # conic in u1 of u0: F^T lift(u0)
        for k in range(6):
            lk = L0[i, k]
            a0 += F[k, 0] * lk
            a1 += F[k, 1] * lk
            a2 += F[k, 2] * lk
            a3 += F[k, 3] * lk
            a4 += F[k, 4] * lk
            a5 += F[k, 5] * lk
        x1, y1 = u1[i, 0], u1[i, 1]
        gx = 2 * a0 * x1 + a1 * y1 + a2
        gy = a1 * x1 + 2 * a3 * y1 + a4
        q = (a0 * x1 + a1 * y1 + a2) * x1 + (a3 * y1 + a4) * y1 + a5
        n2 = gx * gx + gy * gy
        if symmetric:
            b0 = b1 = b2 = b3 = b4 = 0.0  # conic in u0 of u1: F lift(u1) (its constant term is not needed)
            for k in range(6):
                lk = L1[i, k]
                b0 += F[0, k] * lk
                b1 += F[1, k] * lk
                b2 += F[2, k] * lk
                b3 += F[3, k] * lk
                b4 += F[4, k] * lk
            x0, y0 = u0[i, 0], u0[i, 1]
            hx = 2 * b0 * x0 + b1 * y0 + b2
            hy = b1 * x0 + 2 * b3 * y0 + b4
            n2 += hx * hx + hy * hy
        out[i] = q / max(sqrt(n2), 1e-300) * sw[i]


@_jit
def _canonical(R: np.ndarray, t: np.ndarray, gmode: int, gvec: np.ndarray) -> np.ndarray:
    """``t`` less its component along the gauge: none (0), ``gvec`` (1) or ``R gvec`` (2)."""
    if gmode == 0:
        return t
    g = gvec.copy()
    if gmode == 2:
        for i in range(3):
            g[i] = R[i, 0] * gvec[0] + R[i, 1] * gvec[1] + R[i, 2] * gvec[2]
    return t - (t[0] * g[0] + t[1] * g[1] + t[2] * g[2]) * g


@_jit
def _rotation(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula (as ``refine._rotation``)."""
    th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if th < 1e-12:
        return np.eye(3)
    k0, k1, k2 = w[0] / th, w[1] / th, w[2] / th
    K = np.array([[0.0, -k2, k1], [k2, 0.0, -k0], [-k1, k0, 0.0]])
    return np.eye(3) + sin(th) * K + (1 - cos(th)) * _matmul3(K, K)


@_jit
def lm_sampson(P0: np.ndarray, P1: np.ndarray, L0: np.ndarray, u0: np.ndarray, L1: np.ndarray, u1: np.ndarray,
               sw: np.ndarray, symmetric: bool, R: np.ndarray, t: np.ndarray, gmode: int, gvec: np.ndarray,
               jac_rotations: np.ndarray, h: float, t_cap: float, max_iter: int, tol: float,
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """Levenberg-Marquardt on the Sampson distances over the motion: ``(R, t, sum of squares)``.

    The loop of :func:`cameras.epipolar.refine_sampson` step for step (forward-difference Jacobian, damping
    ``lam`` from 1e-3, ten times up on a rejected step and down on an accepted one, steps shortened to keep
    ``|t| <= t_cap``); ``t`` is already canonical (no component along the gauge).
    """
    n = L0.shape[0]
    F = np.empty((6, 6))
    r = np.empty(n)
    rn = np.empty(n)
    rk = np.empty(n)
    J = np.empty((n, 6))
    _fundamental(P0, P1, R, t, F)
    _residuals(F, L0, u0, L1, u1, sw, symmetric, r)
    cost = 0.0
    for i in range(n):
        cost += r[i] * r[i]
    lam = 1e-3
    for _ in range(max_iter):
        for k in range(6):  # the Jacobian's six poses: rotation steps, then translation steps
            Rk = _matmul3(jac_rotations[k], R)
            tk = t.copy()
            if k >= 3:
                tk[k - 3] += h
            tk = _canonical(Rk, tk, gmode, gvec)
            _fundamental(P0, P1, Rk, tk, F)
            _residuals(F, L0, u0, L1, u1, sw, symmetric, rk)
            for i in range(n):
                J[i, k] = (rk[i] - r[i]) / h
        A = np.zeros((6, 6))
        g = np.zeros(6)
        for i in range(n):
            for a in range(6):
                ja = J[i, a]
                g[a] += ja * r[i]
                for b in range(a, 6):
                    A[a, b] += ja * J[i, b]
        for a in range(6):
            for b in range(a):
                A[a, b] = A[b, a]
        improved = False
        cn = np.inf
        Rn, tn = R, t
        for _inner in range(10):
            M = A.copy()
            for d in range(6):
                M[d, d] += lam * max(A[d, d], 1e-12)
            step, ok = _solve(M, -g)
            if not ok:  # singular, or not finite: a larger damping
                lam *= 10
                continue
            tnew = t + step[3:]
            # shorten the step: stay in the nearest minimum, off the scale valley
            if sqrt(tnew[0] ** 2 + tnew[1] ** 2 + tnew[2] ** 2) > t_cap:
                dt = step[3:]
                qa = dt[0] * dt[0] + dt[1] * dt[1] + dt[2] * dt[2]
                qb = 2 * (t[0] * dt[0] + t[1] * dt[1] + t[2] * dt[2])
                qc = t[0] * t[0] + t[1] * t[1] + t[2] * t[2] - t_cap * t_cap
                a = (-qb + sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
                step = step * min(max(a, 0.0), 1.0)
            Rn = _matmul3(_rotation(step[:3]), R)
            tn = _canonical(Rn, t + step[3:], gmode, gvec)
            _fundamental(P0, P1, Rn, tn, F)
            _residuals(F, L0, u0, L1, u1, sw, symmetric, rn)
            cn = 0.0
            for i in range(n):
                cn += rn[i] * rn[i]
            if isfinite(cn) and cn < cost:
                improved = True
                break
            lam *= 10
        if not improved:
            break
        done = cost - cn <= tol * cost
        R, t, cost = Rn, tn, cn
        r, rn = rn, r
        lam = max(lam / 10, 1e-9)
        if done:
            break
    return R, t, cost

"""The compiled loops of the relative-pose estimator (Numba): Levenberg-Marquardt on the Sampson distances
(:func:`cameras.epipolar.refine_sampson`) and the Newton solvers of the generalized epipolar constraint (RANSAC's
samples). One module, so that an edit anywhere recompiles every kernel (Numba checks a cached function's own file)."""

from __future__ import annotations

import sys
import warnings
from math import cos, isfinite, sin, sqrt
from typing import Any

import numpy as np

__all__ = ["as_kernel_array", "gauge_mode", "jitted", "lm_sampson", "newton_starts", "varpro_starts"]


#: The functions the kernels are made of, in definition order (``_kernel`` registers them; ``jitted`` compiles them).
_KERNELS: list[str] = []


def _kernel(func: Any) -> Any:
    """Register ``func`` as a kernel: it stays plain Python here; :func:`jitted` replaces it with its compiled form."""
    _KERNELS.append(func.__name__)
    return func


def _njit(func: Any) -> Any:
    """``numba.njit`` with NumPy's float semantics (a division by zero gives inf / nan, as the NumPy code did: the
    callers drop non-finite roots; Numba's default raises ``ZeroDivisionError``) and the machine code cached
    (in ``NUMBA_CACHE_DIR`` when set and writable, else ``__pycache__`` beside this file, else Numba's user-wide
    cache): only the first call on a machine compiles. Where no cache location is writable (a read-only install
    without a home) it compiles in memory in each process, with one warning, instead of failing."""
    import numba  # heavy: Numba (and LLVM) load with the first relative-pose solve, not on `import cameras`

    try:
        return numba.njit(cache=True, nogil=True, error_model="numpy")(func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        global _NO_CACHE_WARNED
        if not _NO_CACHE_WARNED:
            _NO_CACHE_WARNED = True
            warnings.warn("no writable cache folder for Numba: lincam's relative-pose kernels compile in every process "
                          "(about 15 s on its first call); set NUMBA_CACHE_DIR to a writable folder", RuntimeWarning,
                          stacklevel=2)
        return numba.njit(nogil=True, error_model="numpy")(func)


_NO_CACHE_WARNED = False


def jitted() -> Any:
    """This module with every kernel replaced by its Numba dispatcher (done once; the machine code itself compiles
    on each kernel's first call, or loads from the cache): ``jitted().lm_sampson(...)``."""
    global _JITTED
    module = sys.modules[__name__]
    if not _JITTED:
        for name in _KERNELS:  # globals first: a kernel's callees resolve to dispatchers when it compiles
            setattr(module, name, _njit(getattr(module, name)))
        _JITTED = True
    return module


_JITTED = False


def as_kernel_array(x: Any) -> np.ndarray:
    """``x`` as the kernels take every array: float64, C-contiguous and writable (a copy only where it is not).
    Numba compiles one machine code per argument type, and a read-only or strided array is another type: it would
    compile again (seconds) in the middle of a call."""
    return np.require(x, dtype=np.float64, requirements=["C", "W"])


def gauge_mode(gauge: tuple[Any, Any]) -> tuple[int, np.ndarray]:
    """The kernels' form of the unobservable direction of ``t`` given as ``(g0, g1)`` (an orthographic camera's ray
    direction, camera 0's or 1's frame, else None): ``(1, g1)`` (``t`` has no component along ``g1``), ``(2, g0)``
    (none along ``R g0``) or ``(0, zeros)`` (no gauge)."""
    g0, g1 = gauge
    if g1 is not None:
        return 1, as_kernel_array(g1)
    if g0 is not None:
        return 2, as_kernel_array(g0)
    return 0, np.zeros(3)


# every array argument is as as_kernel_array makes it (refine_sampson and relpose's solvers make it so)


@_kernel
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


@_kernel
def _matmul3(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` of two 3 x 3 matrices."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@_kernel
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


@_kernel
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


@_kernel
def _gauge(R: np.ndarray, gmode: int, gvec: np.ndarray) -> np.ndarray:
    """The unobservable direction of ``t`` at ``R``: ``gvec`` (1) or ``R gvec`` (2); zeros for none (0)."""
    if gmode == 0:
        return np.zeros(3)
    if gmode == 1:
        return gvec.copy()
    g = np.empty(3)
    for i in range(3):
        g[i] = R[i, 0] * gvec[0] + R[i, 1] * gvec[1] + R[i, 2] * gvec[2]
    return g


@_kernel
def _project(t: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``t`` less its component along ``g`` (``g = 0``: ``t``)."""
    d = t[0] * g[0] + t[1] * g[1] + t[2] * g[2]
    return t - d * g


@_kernel
def _sumsq(f: np.ndarray) -> float:
    """``sum(f^2)`` of a vector."""
    c = 0.0
    for i in range(f.shape[0]):
        c += f[i] * f[i]
    return c


@_kernel
def _project_rows(A: np.ndarray, g: np.ndarray) -> None:
    """Each row of the (n, 3) ``A`` less its component along the unit ``g``, in place."""
    for i in range(A.shape[0]):
        d = A[i, 0] * g[0] + A[i, 1] * g[1] + A[i, 2] * g[2]
        A[i, 0] -= d * g[0]
        A[i, 1] -= d * g[1]
        A[i, 2] -= d * g[2]


@_kernel
def _rotation(w: np.ndarray, small: float) -> np.ndarray:
    """Rodrigues' formula; the identity below ``|w| = small`` (the refinement's 1e-12, as ``refine._rotation``;
    the Newton solvers pass 0: their ``w = 0`` gives the identity through ``K = 0``)."""
    th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if th < small:
        return np.eye(3)
    s = max(th, 1e-300)
    k0, k1, k2 = w[0] / s, w[1] / s, w[2] / s
    K = np.array([[0.0, -k2, k1], [k2, 0.0, -k0], [-k1, k0, 0.0]])
    a, c = sin(th), 1 - cos(th)
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            KK = K[i, 0] * K[0, j] + K[i, 1] * K[1, j] + K[i, 2] * K[2, j]
            R[i, j] = (1.0 if i == j else 0.0) + a * K[i, j] + c * KK
    return R


@_kernel
def lm_sampson(P0: np.ndarray, P1: np.ndarray, L0: np.ndarray, u0: np.ndarray, L1: np.ndarray, u1: np.ndarray,
               sw: np.ndarray, symmetric: bool, R: np.ndarray, t: np.ndarray, gmode: int, gvec: np.ndarray,
               jac_rotations: np.ndarray, h: float, max_growth: float, t_floor: float, max_iter: int, tol: float,
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """Levenberg-Marquardt on the Sampson distances over the motion: ``(R, t, sum of squares)``.

    The loop of :func:`cameras.epipolar.refine_sampson` step for step (forward-difference Jacobian, damping
    ``lam`` from 1e-3, ten times up on a rejected step and down on an accepted one, steps shortened to keep
    ``|t| <= max_growth * max(|t_start|, t_floor)``, ``t`` kept without a component along the gauge).
    """
    t = _project(t, _gauge(R, gmode, gvec))
    t_cap = max_growth * max(sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]), t_floor)
    n = L0.shape[0]
    F = np.empty((6, 6))
    r = np.empty(n)
    rn = np.empty(n)
    rk = np.empty(n)
    J = np.empty((n, 6))
    _fundamental(P0, P1, R, t, F)
    _residuals(F, L0, u0, L1, u1, sw, symmetric, r)
    cost = _sumsq(r)
    lam = 1e-3
    for _ in range(max_iter):
        for k in range(6):  # the Jacobian's six poses: rotation steps, then translation steps
            Rk = _matmul3(jac_rotations[k], R)
            tk = t.copy()
            if k >= 3:
                tk[k - 3] += h
            tk = _project(tk, _gauge(Rk, gmode, gvec))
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
            Rn = _matmul3(_rotation(step[:3], 1e-12), R)
            tn = _project(t + step[3:], _gauge(Rn, gmode, gvec))
            _fundamental(P0, P1, Rn, tn, F)
            _residuals(F, L0, u0, L1, u1, sw, symmetric, rn)
            cn = _sumsq(rn)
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


# The Newton solvers of the generalized epipolar constraint: the loops of relpose._solve_batch and
# relpose._solve_varpro_batch, one start after another.


@_kernel
def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` by loops (a matrix product's BLAS binding compiles for seconds; these are tiny)."""
    C = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                C[i, j] += a * B[k, j]
    return C


@_kernel
def _gec(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray, t: np.ndarray,
         f: np.ndarray, J: np.ndarray) -> None:
    """The generalized epipolar constraint ``f = (R o0 + t - o1) . (R d0 x d1)`` (n,) and its Jacobian (n, 6) in
    ``(dw, dt)``."""
    for i in range(o0.shape[0]):
        p0 = R[0, 0] * o0[i, 0] + R[0, 1] * o0[i, 1] + R[0, 2] * o0[i, 2]
        p1 = R[1, 0] * o0[i, 0] + R[1, 1] * o0[i, 1] + R[1, 2] * o0[i, 2]
        p2 = R[2, 0] * o0[i, 0] + R[2, 1] * o0[i, 1] + R[2, 2] * o0[i, 2]
        q0 = R[0, 0] * d0[i, 0] + R[0, 1] * d0[i, 1] + R[0, 2] * d0[i, 2]
        q1 = R[1, 0] * d0[i, 0] + R[1, 1] * d0[i, 1] + R[1, 2] * d0[i, 2]
        q2 = R[2, 0] * d0[i, 0] + R[2, 1] * d0[i, 1] + R[2, 2] * d0[i, 2]
        e0, e1, e2 = d1[i, 0], d1[i, 1], d1[i, 2]
        a0, a1, a2 = p0 + (t[0] - o1[i, 0]), p1 + (t[1] - o1[i, 1]), p2 + (t[2] - o1[i, 2])
        b0, b1, b2 = q1 * e2 - q2 * e1, q2 * e0 - q0 * e2, q0 * e1 - q1 * e0
        f[i] = a0 * b0 + a1 * b1 + a2 * b2
        qa = q0 * a0 + q1 * a1 + q2 * a2
        qd = q0 * e0 + q1 * e1 + q2 * e2
        J[i, 0] = (p1 * b2 - p2 * b1) + e0 * qa - a0 * qd
        J[i, 1] = (p2 * b0 - p0 * b2) + e1 * qa - a1 * qd
        J[i, 2] = (p0 * b1 - p1 * b0) + e2 * qa - a2 * qd
        J[i, 3], J[i, 4], J[i, 5] = b0, b1, b2


@_kernel
def _solve3(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^-1 b`` of a 3 x 3 system, (3, m), by the adjugate (singular: inf / nan)."""
    adj = np.empty((3, 3))  # rows: the cross products of the columns (1, 2), (2, 0), (0, 1)
    for r in range(3):
        u, v = (r + 1) % 3, (r + 2) % 3
        adj[r, 0] = A[1, u] * A[2, v] - A[2, u] * A[1, v]
        adj[r, 1] = A[2, u] * A[0, v] - A[0, u] * A[2, v]
        adj[r, 2] = A[0, u] * A[1, v] - A[1, u] * A[0, v]
    det = A[0, 0] * adj[0, 0] + A[1, 0] * adj[0, 1] + A[2, 0] * adj[0, 2]
    m = b.shape[1]
    x = np.empty((3, m))
    for i in range(3):
        for j in range(m):
            x[i, j] = (adj[i, 0] * b[0, j] + adj[i, 1] * b[1, j] + adj[i, 2] * b[2, j]) / det
    return x


@_kernel
def _fill(A: np.ndarray, g: np.ndarray, gmode: int) -> np.ndarray:
    """``A`` plus ``trace(A) g g^T`` along the gauge and a ridge of ``1e-13 trace(A)`` (invertible)."""
    tr = A[0, 0] + A[1, 1] + A[2, 2]
    B = A.copy()
    if gmode != 0:
        for i in range(3):
            for j in range(3):
                B[i, j] += tr * (g[i] * g[j])
    for i in range(3):
        B[i, i] += 1e-13 * tr + 1e-300
    return B


@_kernel
def _best_t(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray, gmode: int,
            gvec: np.ndarray) -> np.ndarray:
    """The ``t`` that minimizes ``|f|^2`` at ``R`` (a 3 x 3 least squares: ``f`` is linear in ``t``)."""
    n = o0.shape[0]
    g = _gauge(R, gmode, gvec)
    bT = np.empty((3, n))
    c = np.empty((n, 1))
    for i in range(n):
        p0 = R[0, 0] * o0[i, 0] + R[0, 1] * o0[i, 1] + R[0, 2] * o0[i, 2]
        p1 = R[1, 0] * o0[i, 0] + R[1, 1] * o0[i, 1] + R[1, 2] * o0[i, 2]
        p2 = R[2, 0] * o0[i, 0] + R[2, 1] * o0[i, 1] + R[2, 2] * o0[i, 2]
        q0 = R[0, 0] * d0[i, 0] + R[0, 1] * d0[i, 1] + R[0, 2] * d0[i, 2]
        q1 = R[1, 0] * d0[i, 0] + R[1, 1] * d0[i, 1] + R[1, 2] * d0[i, 2]
        q2 = R[2, 0] * d0[i, 0] + R[2, 1] * d0[i, 1] + R[2, 2] * d0[i, 2]
        e0, e1, e2 = d1[i, 0], d1[i, 1], d1[i, 2]
        b0, b1, b2 = q1 * e2 - q2 * e1, q2 * e0 - q0 * e2, q0 * e1 - q1 * e0
        c[i, 0] = (p0 - o1[i, 0]) * b0 + (p1 - o1[i, 1]) * b1 + (p2 - o1[i, 2]) * b2
        if gmode != 0:
            bg = b0 * g[0] + b1 * g[1] + b2 * g[2]
            b0, b1, b2 = b0 - bg * g[0], b1 - bg * g[1], b2 - bg * g[2]
        bT[0, i], bT[1, i], bT[2, i] = b0, b1, b2
    A = _fill(_mm(bT, bT.T), g, gmode)
    t = -_solve3(A, _mm(bT, c))[:, 0]
    return _project(t, g)


@_kernel
def _judge(cost: float, cn: float, negligible: bool, n: int, mu: float) -> tuple[bool, float, bool]:
    """The Newton solvers' rule for a step to ``|f|^2 = cn`` from ``cost``: ``(taken, damping, stop)``. Taken when
    finite and not higher; the damping ``mu`` ten times down then (at least 1e-12), ten times up otherwise; stop
    where the step became negligible (``negligible``, or the cost changed by < 1e-12 of itself, or it is
    <= 1e-30 n) or where no damping lowers the cost (``mu > 1e3``: a stationary point), or at a zero cost."""
    ok = isfinite(cn) and cn <= cost
    if ok:
        small = negligible or cost - cn <= 1e-12 * cost or cn <= 1e-30 * n
        return True, max(mu / 10, 1e-12), small or cn == 0
    return False, mu * 10, mu * 10 > 1e3 or cost == 0


@_kernel
def _damp(M: np.ndarray, mu: float) -> None:
    """The Newton solvers' Levenberg-Marquardt damping of the normal matrix ``M`` (m, m) in place: each diagonal
    entry grows by ``mu`` times itself, at least ``mu`` times 1e-12 of the largest (and 1e-300)."""
    dmax = M[0, 0]
    for d in range(1, M.shape[0]):
        if M[d, d] > dmax:
            dmax = M[d, d]
    for d in range(M.shape[0]):
        M[d, d] += mu * max(M[d, d], 1e-12 * dmax + 1e-300)


@_kernel
def newton_starts(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R0: np.ndarray, t0: np.ndarray,
                  max_iter: int, tol: float, gmode: int, gvec: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg-damped Newton from K starts ``(R0, t0)`` (K, 3, 3), (K, 3), start k on its own rays (K, n, 3):
    ``(R, t, rms, converged)``."""
    K, n = o0.shape[0], o0.shape[1]
    Rs, ts = np.empty((K, 3, 3)), np.empty((K, 3))
    rms, conv = np.empty(K), np.zeros(K, dtype=np.bool_)
    f, J = np.empty(n), np.empty((n, 6))
    fn, Jn = np.empty(n), np.empty((n, 6))
    for k in range(K):
        R = R0[k].copy()
        t = _project(t0[k].copy(), _gauge(R, gmode, gvec))
        _gec(o0[k], d0[k], o1[k], d1[k], R, t, f, J)
        cost = _sumsq(f)
        mu = 1e-6
        for _ in range(max_iter):
            Ja = J.copy()
            if gmode != 0:  # t steps orthogonal to the gauge: project the t columns of J
                _project_rows(Ja[:, 3:], _gauge(R, gmode, gvec))
            M = _mm(Ja.T, Ja)
            gr = _mm(Ja.T, f.reshape(n, 1))[:, 0]
            _damp(M, mu)
            step, good = _solve(M, -gr)
            if not good:  # singular or not finite: no step that lowers the cost
                step = np.full(6, np.nan)
            Rn = _matmul3(_rotation(step[:3], 0.0), R)
            tn = _project(t + step[3:], _gauge(Rn, gmode, gvec))
            _gec(o0[k], d0[k], o1[k], d1[k], Rn, tn, fn, Jn)
            sn = sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2 + step[3] ** 2 + step[4] ** 2 + step[5] ** 2)
            cn = _sumsq(fn)
            taken, mu, stop = _judge(cost, cn, sn <= tol * (1.0 + sqrt(tn[0] ** 2 + tn[1] ** 2 + tn[2] ** 2)), n, mu)
            if taken:
                R, t, cost = Rn, tn, cn
                f, fn = fn, f
                J, Jn = Jn, J
            if stop:
                conv[k] = True
                break
        Rs[k], ts[k], rms[k] = R, t, sqrt(cost / max(n, 1))
    return Rs, ts, rms, conv


@_kernel
def varpro_starts(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R0: np.ndarray, max_iter: int,
                  tol: float, gmode: int, gvec: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Variable projection from K starting rotations (K, 3, 3), start k on its own rays (K, n, 3): ``(R, t, rms,
    converged)``."""
    K, n = o0.shape[0], o0.shape[1]
    Rs, ts = np.empty((K, 3, 3)), np.empty((K, 3))
    rms, conv = np.empty(K), np.zeros(K, dtype=np.bool_)
    f, J = np.empty(n), np.empty((n, 6))
    fn, Jn = np.empty(n), np.empty((n, 6))
    for k in range(K):
        R = R0[k].copy()
        t = _best_t(o0[k], d0[k], o1[k], d1[k], R, gmode, gvec)
        _gec(o0[k], d0[k], o1[k], d1[k], R, t, f, J)
        cost = _sumsq(f)
        mu = 1e-6
        for _ in range(max_iter):
            g = _gauge(R, gmode, gvec)
            Bm = J[:, 3:].copy()
            if gmode != 0:
                _project_rows(Bm, g)
            BT = Bm.T.copy()
            BB = _fill(_mm(BT, Bm), g, gmode)
            Jw = J[:, :3].copy()
            Jp = Jw - _mm(Bm, _solve3(BB, _mm(BT, Jw)))
            M = _mm(Jp.T, Jp)
            gr = _mm(Jp.T, f.reshape(n, 1))
            _damp(M, mu)
            step = -_solve3(M, gr)[:, 0]
            if not (isfinite(step[0]) and isfinite(step[1]) and isfinite(step[2])):
                step[:] = 0.0  # a singular system: no step (the start stops below)
            Rn = _matmul3(_rotation(step, 0.0), R)
            tn = _best_t(o0[k], d0[k], o1[k], d1[k], Rn, gmode, gvec)
            _gec(o0[k], d0[k], o1[k], d1[k], Rn, tn, fn, Jn)
            cn = _sumsq(fn)
            taken, mu, stop = _judge(cost, cn, sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2) <= tol, n, mu)
            if taken:
                R, t, cost = Rn, tn, cn
                f, fn = fn, f
                J, Jn = Jn, J
            if stop:
                conv[k] = True
                break
        Rs[k], ts[k], rms[k] = R, t, sqrt(cost / max(n, 1))
    return Rs, ts, rms, conv

"""The compiled Newton solvers of the generalized epipolar constraint (joint, and with ``t`` eliminated), one start
after another: the loops of ``relpose._solve_batch`` and ``relpose._solve_varpro_batch`` (Numba)."""

from __future__ import annotations

from math import cos, isfinite, sin, sqrt

import numpy as np

from ._lm import _jit, _solve

__all__ = ["newton_starts", "varpro_starts"]

# every array argument is float64 and C-contiguous (relpose makes it so); the machine code is cached (see _jit)


@_jit
def _rotation(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula as ``relpose._rotations`` (no small-angle branch: ``w = 0`` gives the identity)."""
    th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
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


@_jit
def _times(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` of two 3 x 3 matrices."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@_jit
def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` by loops (a matrix product's BLAS binding compiles for seconds; these are tiny)."""
    C = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                C[i, j] += a * B[k, j]
    return C


@_jit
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


@_jit
def _project(t: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``t`` less its component along ``g`` (``g = 0``: ``t``)."""
    d = t[0] * g[0] + t[1] * g[1] + t[2] * g[2]
    return t - d * g


@_jit
def _gec(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray, t: np.ndarray,
         f: np.ndarray, J: np.ndarray) -> None:
    """``f = (R o0 + t - o1) . (R d0 x d1)`` (n,) and its Jacobian (n, 6) in ``(dw, dt)`` (as ``relpose._gec``)."""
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


@_jit
def _solve3(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^-1 b`` of a 3 x 3 system, (3, m), by the adjugate (as ``relpose._solve3``: singular gives inf / nan)."""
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


@_jit
def _fill(A: np.ndarray, g: np.ndarray, gmode: int) -> np.ndarray:
    """``A`` plus ``trace(A) g g^T`` along the gauge and a ridge of ``1e-13 trace(A)`` (``relpose._gauge_fill``)."""
    tr = A[0, 0] + A[1, 1] + A[2, 2]
    B = A.copy()
    if gmode != 0:
        for i in range(3):
            for j in range(3):
                B[i, j] += tr * (g[i] * g[j])
    for i in range(3):
        B[i, i] += 1e-13 * tr + 1e-300
    return B


@_jit
def _best_t(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R: np.ndarray, gmode: int,
            gvec: np.ndarray) -> np.ndarray:
    """The ``t`` that minimizes ``|f|^2`` at ``R`` (a 3 x 3 least squares; as ``relpose._best_t``)."""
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


@_jit
def newton_starts(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R0: np.ndarray, t0: np.ndarray,
                  max_iter: int, tol: float, gmode: int, gvec: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg-damped Newton from K starts ``(R0, t0)`` (K, 3, 3), (K, 3), start k on its own rays (K, n, 3):
    ``(R, t, rms, converged)``, the steps of ``relpose._solve_batch``."""
    K, n = o0.shape[0], o0.shape[1]
    Rs, ts = np.empty((K, 3, 3)), np.empty((K, 3))
    rms, conv = np.empty(K), np.zeros(K, dtype=np.bool_)
    f, J = np.empty(n), np.empty((n, 6))
    fn, Jn = np.empty(n), np.empty((n, 6))
    for k in range(K):
        R = R0[k].copy()
        t = _project(t0[k].copy(), _gauge(R, gmode, gvec))
        _gec(o0[k], d0[k], o1[k], d1[k], R, t, f, J)
        cost = 0.0
        for i in range(n):
            cost += f[i] * f[i]
        mu = 1e-6
        for _ in range(max_iter):
            Ja = J.copy()
            if gmode != 0:  # t steps orthogonal to the gauge: project the t columns of J
                g = _gauge(R, gmode, gvec)
                for i in range(n):
                    d = Ja[i, 3] * g[0] + Ja[i, 4] * g[1] + Ja[i, 5] * g[2]
                    Ja[i, 3] -= d * g[0]
                    Ja[i, 4] -= d * g[1]
                    Ja[i, 5] -= d * g[2]
            M = _mm(Ja.T, Ja)
            gr = _mm(Ja.T, f.reshape(n, 1))[:, 0]
            dmax = max(M[0, 0], M[1, 1], M[2, 2], M[3, 3], M[4, 4], M[5, 5])
            for d in range(6):
                M[d, d] += mu * max(M[d, d], 1e-12 * dmax + 1e-300)
            step, good = _solve(M, -gr)
            if not good:  # singular or not finite: no step that lowers the cost
                step = np.full(6, np.nan)
            Rn = _times(_rotation(step[:3]), R)
            tn = _project(t + step[3:], _gauge(Rn, gmode, gvec))
            _gec(o0[k], d0[k], o1[k], d1[k], Rn, tn, fn, Jn)
            cn = 0.0
            for i in range(n):
                cn += fn[i] * fn[i]
            ok = isfinite(cn) and cn <= cost
            small = False
            if ok:
                sn = sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2 + step[3] ** 2 + step[4] ** 2 + step[5] ** 2)
                tnorm = sqrt(tn[0] ** 2 + tn[1] ** 2 + tn[2] ** 2)
                small = sn <= tol * (1.0 + tnorm) or cost - cn <= 1e-12 * cost or cn <= 1e-30 * n
                R, t, cost = Rn, tn, cn
                f, fn = fn, f
                J, Jn = Jn, J
            mu = max(mu / 10, 1e-12) if ok else mu * 10
            # stop where the step became negligible, or where no damping decreases |f|^2 (a stationary point)
            if small or (not ok and mu > 1e3) or cost == 0:
                conv[k] = True
                break
        Rs[k], ts[k], rms[k] = R, t, sqrt(cost / max(n, 1))
    return Rs, ts, rms, conv


@_jit
def varpro_starts(o0: np.ndarray, d0: np.ndarray, o1: np.ndarray, d1: np.ndarray, R0: np.ndarray, max_iter: int,
                  tol: float, gmode: int, gvec: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Variable projection from K starting rotations (K, 3, 3), start k on its own rays (K, n, 3): ``(R, t, rms,
    converged)``, the steps of ``relpose._solve_varpro_batch``."""
    K, n = o0.shape[0], o0.shape[1]
    Rs, ts = np.empty((K, 3, 3)), np.empty((K, 3))
    rms, conv = np.empty(K), np.zeros(K, dtype=np.bool_)
    f, J = np.empty(n), np.empty((n, 6))
    fn, Jn = np.empty(n), np.empty((n, 6))
    for k in range(K):
        R = R0[k].copy()
        t = _best_t(o0[k], d0[k], o1[k], d1[k], R, gmode, gvec)
        _gec(o0[k], d0[k], o1[k], d1[k], R, t, f, J)
        cost = 0.0
        for i in range(n):
            cost += f[i] * f[i]
        mu = 1e-6
        for _ in range(max_iter):
            g = _gauge(R, gmode, gvec)
            Bm = J[:, 3:].copy()
            if gmode != 0:
                for i in range(n):
                    d = Bm[i, 0] * g[0] + Bm[i, 1] * g[1] + Bm[i, 2] * g[2]
                    Bm[i, 0] -= d * g[0]
                    Bm[i, 1] -= d * g[1]
                    Bm[i, 2] -= d * g[2]
            BT = Bm.T.copy()
            BB = _fill(_mm(BT, Bm), g, gmode)
            Jw = J[:, :3].copy()
            Jp = Jw - _mm(Bm, _solve3(BB, _mm(BT, Jw)))
            M = _mm(Jp.T, Jp)
            gr = _mm(Jp.T, f.reshape(n, 1))
            dmax = max(M[0, 0], M[1, 1], M[2, 2])
            for d in range(3):
                M[d, d] += mu * max(M[d, d], 1e-12 * dmax + 1e-300)
            step = -_solve3(M, gr)[:, 0]
            if not (isfinite(step[0]) and isfinite(step[1]) and isfinite(step[2])):
                step[:] = 0.0  # a singular system: no step (the start stops below)
            Rn = _times(_rotation(step), R)
            tn = _best_t(o0[k], d0[k], o1[k], d1[k], Rn, gmode, gvec)
            _gec(o0[k], d0[k], o1[k], d1[k], Rn, tn, fn, Jn)
            cn = 0.0
            for i in range(n):
                cn += fn[i] * fn[i]
            ok = isfinite(cn) and cn <= cost
            small = False
            if ok:
                sn = sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2)
                small = sn <= tol or cost - cn <= 1e-12 * cost or cn <= 1e-30 * n
                R, t, cost = Rn, tn, cn
                f, fn = fn, f
                J, Jn = Jn, J
            mu = max(mu / 10, 1e-12) if ok else mu * 10
            if small or (not ok and mu > 1e3) or cost == 0:
                conv[k] = True
                break
        Rs[k], ts[k], rms[k] = R, t, sqrt(cost / max(n, 1))
    return Rs, ts, rms, conv

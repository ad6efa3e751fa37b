"""The compiled loops of relative pose (cameras/epipolar/_kernels.py): the Levenberg-Marquardt loop of refine_sampson
against the NumPy code that scores RANSAC's motions (the same fundamental matrices and Sampson distances) and on
exact matches of every non-central kind pair; the Newton solvers against the constraint written in NumPy; NumPy's
float semantics, one machine code per kernel, and the fallback without a writable cache."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import KINDS, random_camera, random_relpose_problem
from scipy.spatial.transform import Rotation

from cameras.epipolar import _kernels as _plain
from cameras.epipolar.refine import (
    _pose_fundamentals,
    _sampson_batch,
    _symmetric_sampson_batch,
    refine_sampson,
    sampson_distances,
)
from cameras.projection import lift

JIT = os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0")  # with NUMBA_DISABLE_JIT=1 the kernels are plain Python
needs_jit = pytest.mark.skipif(not JIT, reason="NUMBA_DISABLE_JIT: no compiled dispatchers")

_kernels = _plain.jitted()  # the module with its kernels compiled (on first call)

PAIRS = [(a, b) for i, a in enumerate(KINDS) for b in KINDS[i:]
         if not (a in ("pinhole", "orthographic") and b in ("pinhole", "orthographic"))]


def _lifted(px: np.ndarray) -> np.ndarray:
    return lift(np.concatenate([px, np.ones((len(px), 1))], axis=1))


def test_the_kernel_fundamental_is_the_numpy_one():
    rng = np.random.default_rng(5)
    for _ in range(20):
        P0, P1 = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
        R, t = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix(), rng.normal(size=3)
        F = np.empty((6, 6))
        _kernels._fundamental(P0, P1, R, t, F)
        ref = _pose_fundamentals(P0, P1, R[None], t[None])[0]
        assert np.abs(F - ref).max() <= 1e-12 * np.abs(ref).max()


@pytest.mark.parametrize("symmetric", [True, False])
def test_the_kernel_sampson_distances_are_the_numpy_ones(symmetric):
    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(2), 300, sigma=1.0, frac=0.3)
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    px0, px1 = np.ascontiguousarray(P["px0"]), np.ascontiguousarray(P["px1"])
    R, t = np.ascontiguousarray(P["T"][:3, :3]), np.ascontiguousarray(P["T"][:3, 3])
    F = _pose_fundamentals(P0, P1, R[None], t[None])
    L0, L1 = _lifted(px0), _lifted(px1)
    ref = (_symmetric_sampson_batch(F, L0, px0, L1, px1) if symmetric else _sampson_batch(F, L0, px1))[0]
    w = np.random.default_rng(0).random(len(px0))
    got = np.empty(len(px0))
    _kernels._residuals(np.ascontiguousarray(F[0]), L0, px0, L1, px1, np.sqrt(w), symmetric, got)
    # outliers have residuals of hundreds of pixels: agreement relative to the largest one
    assert np.abs(got - ref * np.sqrt(w)).max() <= 1e-9 * np.abs(ref).max()


@pytest.mark.parametrize("k0, k1", PAIRS)
def test_refinement_reaches_the_truth_on_exact_matches(k0, k1):
    rng = np.random.default_rng(PAIRS.index((k0, k1)))
    P = random_relpose_problem(k0, k1, rng, 200)  # exact matches, no outliers
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    T = P["T"]
    gauge = tuple(c.centre[:3] / np.linalg.norm(c.centre[:3]) if c.type == "orthographic" else None
                  for c in (P["c0"], P["c1"]))
    R0 = Rotation.from_rotvec(np.radians(0.5) * rng.normal(size=3) / np.sqrt(3)).as_matrix() @ T[:3, :3]
    t0 = T[:3, 3] + 0.02 * np.linalg.norm(T[:3, 3]) * rng.normal(size=3)
    R, t, cost = refine_sampson(P0, P1, P["px0"], P["px1"], R0, t0, symmetric=True, max_iter=200, gauge=gauge)
    before = sampson_distances(P0, P1, P["px0"], P["px1"], R0, t0)
    after = sampson_distances(P0, P1, P["px0"], P["px1"], R, t)
    assert np.isclose(cost, 0.5 * float(after @ after), rtol=1e-9)
    # exact data: the cost falls by orders of magnitude, to near zero pixels
    assert after.max() < 1e-3 * max(before.max(), 1.0) and after.max() < 1e-4, (before.max(), after.max())
    angle = np.degrees(np.linalg.norm(Rotation.from_matrix(R @ T[:3, :3].T).as_rotvec()))
    assert angle < 1e-3
    if gauge[1] is not None:  # t has no component along the unobservable direction
        assert abs(t @ gauge[1]) < 1e-12
    if gauge[0] is not None:
        assert abs(t @ (R @ gauge[0])) < 1e-12


def test_weights_of_zero_leave_a_match_out():
    P = random_relpose_problem("pushbroom", "oblique", np.random.default_rng(4), 100)
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    px1 = P["px1"].copy()
    px1[:10] += 40.0  # ten wrong matches, weighted 0: the fit is that of the other 90
    w = np.r_[np.zeros(10), np.ones(90)]
    T = P["T"]
    a = refine_sampson(P0, P1, P["px0"], px1, T[:3, :3], T[:3, 3] * 1.01, symmetric=True, weights=w, max_iter=200)
    b = refine_sampson(P0, P1, P["px0"][10:], px1[10:], T[:3, :3], T[:3, 3] * 1.01, symmetric=True, max_iter=200)
    assert np.abs(a[0] - b[0]).max() < 1e-9 and np.abs(a[1] - b[1]).max() < 1e-9 * np.linalg.norm(b[1])


def _gec_numpy(o0, d0, o1, d1, R, t):
    """``f = (R o0 + t - o1) . (R d0 x d1)`` written out in NumPy (the constraint the Newton solvers zero)."""
    return np.einsum("ni,ni->n", o0 @ R.T + t - o1, np.cross(d0 @ R.T, d1))


def test_the_newton_residuals_and_jacobian_are_those_of_the_constraint():
    rng = np.random.default_rng(8)
    o0, d0, o1, d1 = (np.ascontiguousarray(rng.normal(size=(7, 3))) for _ in range(4))
    R, t = Rotation.random(random_state=3).as_matrix(), rng.normal(size=3)
    f, J = np.empty(7), np.empty((7, 6))
    _kernels._gec(o0, d0, o1, d1, R, t, f, J)
    assert np.allclose(f, _gec_numpy(o0, d0, o1, d1, R, t), atol=1e-12)
    h = 1e-6  # central differences in (dw, dt) for R <- exp([dw]x) R, t <- t + dt
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        Rp, Rm = (Rotation.from_rotvec(s * e[:3]).as_matrix() @ R for s in (1, -1))
        num = (_gec_numpy(o0, d0, o1, d1, Rp, t + e[3:]) - _gec_numpy(o0, d0, o1, d1, Rm, t - e[3:])) / (2 * h)
        assert np.allclose(J[:, k], num, atol=1e-7), k


@pytest.mark.parametrize("k0, k1", PAIRS)
def test_the_newton_solvers_reach_the_motion_of_an_exact_sample(k0, k1):
    rng = np.random.default_rng(100 + PAIRS.index((k0, k1)))
    for _ in range(5):  # two narrow views may share no scene: draw again
        try:
            P = random_relpose_problem(k0, k1, rng, 60)  # exact matches
            break
        except RuntimeError:
            continue
    T = P["T"]
    o0, d0 = P["c0"].rays(P["px0"])
    o1, d1 = P["c1"].rays(P["px1"])
    gauge = [c.centre[:3] / np.linalg.norm(c.centre[:3]) if c.type == "orthographic" else None
             for c in (P["c0"], P["c1"])]
    gmode, gvec = (1, gauge[1]) if gauge[1] is not None else (2, gauge[0]) if gauge[0] is not None else (0, np.zeros(3))
    k = 5 if gmode else 6  # a minimal sample
    idx = np.stack([rng.choice(60, k, replace=False) for _ in range(4)])
    rays = [np.ascontiguousarray(x[idx]) for x in (o0, d0, o1, d1)]
    turn = np.stack([Rotation.from_rotvec(np.radians(0.2) * v / np.linalg.norm(v)).as_matrix() @ T[:3, :3]
                     for v in rng.normal(size=(4, 3))])  # starts 0.2 degrees off
    t_true = T[:3, 3] if not gmode else T[:3, 3] - (T[:3, 3] @ (g := gvec if gmode == 1 else T[:3, :3] @ gvec)) * g
    for R, t, rms, _ in (_kernels.newton_starts(*rays, turn, np.tile(t_true, (4, 1)) * 0.99, 30, 1e-12, gmode,
                                               np.ascontiguousarray(gvec, dtype=np.float64)),
                         _kernels.varpro_starts(*rays, turn, 30, 1e-12, gmode,
                                               np.ascontiguousarray(gvec, dtype=np.float64))):
        for j in range(4):
            # where a start ends at a root, the sample's own equations hold there (a start may also end in a local
            # minimum of |f|^2 above 0, which RANSAC drops by its rms; a minimal sample has other roots too)
            f = _gec_numpy(rays[0][j], rays[1][j], rays[2][j], rays[3][j], R[j], t[j])
            assert np.isclose(rms[j], np.sqrt(np.mean(f**2)), rtol=1e-6, atol=1e-14)
            if gmode:
                g = gvec if gmode == 1 else R[j] @ gvec
                assert abs(t[j] @ g) < 1e-12
        # from 0.2 degrees off, the starts reach the true motion (its basin)
        hit = [np.degrees(np.linalg.norm(Rotation.from_matrix(R[j] @ T[:3, :3].T).as_rotvec())) < 1e-5 and
               np.linalg.norm(t[j] - t_true) < 1e-6 * (1 + np.linalg.norm(t_true)) for j in range(4)]
        assert sum(hit) >= 3, hit


@needs_jit
def test_no_writable_cache_location_compiles_in_memory(monkeypatch):
    # a read-only install without a home: Numba's cache=True raises "no locator available" at decoration; the
    # kernels then compile in memory (each process), after one warning, instead of failing the import
    import numba

    real = numba.njit

    def njit(*args, **kwargs):
        if kwargs.get("cache"):
            def deco(func):
                raise RuntimeError(f"cannot cache function {func.__name__!r}: no locator available for file 'x'")
            return deco
        return real(*args, **kwargs)

    monkeypatch.setattr(numba, "njit", njit)
    monkeypatch.setattr(_kernels, "_NO_CACHE_WARNED", False)
    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_DIR"):
        jitted = _kernels._njit(lambda x: 2 * x)
    assert jitted(21) == 42
    assert type(jitted._cache).__name__ == "NullCache"  # compiled, not cached
    _kernels._njit(lambda x: 3 * x)  # warned once per process: no second warning (pytest's filter would raise)


@needs_jit
def test_read_only_or_strided_inputs_compile_no_second_machine_code():
    # Numba compiles one machine code per argument type; a read-only or Fortran-ordered array is another type and
    # would compile again (seconds) in the middle of a call: the wrappers hand the kernels one type only
    from cameras.epipolar import estimate_relative_pose, solve_generalized_epipolar

    P = random_relpose_problem("orthographic", "pencil", np.random.default_rng(1), 100, sigma=1.0, frac=0.2)
    px0 = P["px0"].copy()
    px0.setflags(write=False)
    px1 = np.asfortranarray(P["px1"])
    for c0, c1, a, b in ((P["c0"], P["c1"], px0, px1), (P["c1"], P["c0"], px1, px0)):
        assert estimate_relative_pose(c0, c1, a, b, residual_threshold=3.0)
    T = P["T"][:3]
    refine_sampson(P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix(), px0, px1, T[:, :3],
                   T[:, 3], weights=np.ones(200)[::2])
    o0, d0 = P["c0"].rays(P["px0"][:6])
    o1, d1 = P["c1"].rays(P["px1"][:6])
    for x in (o0, d0, o1, d1):
        x.setflags(write=False)
    solve_generalized_epipolar(o0, d0, o1, d1)  # shared (N, 3) rays, read-only
    for kernel in (_kernels.lm_sampson, _kernels.newton_starts, _kernels.varpro_starts):
        assert len(kernel.signatures) == 1, kernel.signatures
        for arg in kernel.signatures[0]:  # every array argument float64, C-contiguous and writable
            if hasattr(arg, "layout"):
                assert (str(arg.dtype), arg.layout, arg.mutable) == ("float64", "C", True), arg


def test_a_division_by_zero_is_a_non_finite_value_not_an_exception():
    # the same non-central camera twice, exact matches, no motion: every R d0 x d1 is 0, so variable projection's
    # 3x3 systems are singular (0 / 0); the NumPy solvers gave nan there and RANSAC dropped the start. Numba's
    # default error model raised ZeroDivisionError out of estimate_relative_pose (found by a review)
    from cameras.epipolar import estimate_relative_pose

    rng = np.random.default_rng(0)
    for kind in ("two-slit", "pushbroom", "pencil", "oblique"):
        cam = random_camera(kind, rng)
        px = rng.uniform([0, 0], [cam.width, cam.height], (40, 2))
        res = estimate_relative_pose(cam, cam, px, px)  # truthy or falsy with a reason, never an exception
        assert bool(res) or res.message
    # parallel rays: the best t of a rotation is 0 / 0, nan as in NumPy (and the start is dropped by its rms)
    R, t, rms, _ = _kernels.varpro_starts(*(np.ones((1, 4, 3)) for _ in range(4)), np.eye(3)[None], 5, 1e-12, 0,
                                          np.zeros(3))
    assert np.isnan(rms[0])
    # refine_sampson with every weight 0 and a cap below |t|: the shortened step divides by |dt|^2 = 0
    P = random_relpose_problem("two-slit", "pencil", rng, 30)
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    T = P["T"]
    R, t, cost = refine_sampson(P0, P1, P["px0"], P["px1"], T[:3, :3], T[:3, 3], weights=np.zeros(30),
                                max_growth=0.5, symmetric=True)
    assert cost == 0.0 and np.array_equal(R, T[:3, :3])


def test_refine_sampson_checks_its_arguments_as_before():
    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(3), 30)
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    T = P["T"]
    args = (P0, P1, P["px0"], P["px1"], T[:3, :3], T[:3, 3])
    one = refine_sampson(*args, weights=2.0, symmetric=True)  # a scalar weight weighs every match
    every = refine_sampson(*args, weights=np.full(30, 2.0), symmetric=True)
    assert np.array_equal(one[0], every[0]) and one[2] == every[2]
    with pytest.raises(TypeError):
        refine_sampson(*args, max_iter=2.5)
    with pytest.raises(ValueError, match="`R`, `t`: expected shapes"):
        refine_sampson(P0, P1, P["px0"], P["px1"], T[:3, :3], T[:3, 3][:, None])

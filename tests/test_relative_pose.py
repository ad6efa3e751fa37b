"""estimate_relative_pose: the robust one-call pipeline, its 6-match solver, cheirality and bad input."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import make_camera, synthetic_matches
from scipy.spatial.transform import Rotation

import cameras
from cameras.epipolar import (
    DEFAULT_ROTATIONS,
    EstimationFailure,
    GeneralizedEpipolarModel,
    RelativePose,
    estimate_relative_pose,
    ransac,
    relative_pose,
    solve_generalized_epipolar,
)


def _matches(k0: str, k1: str, seed: int, n: int = 150, sigma: float = 0.0, frac: float = 0.0,
             size: tuple[int, int] = (640, 480)):
    """Camera 0 at the origin, camera 1 moved by T (X1 = R X0 + t); noisy image 1 with uniform outliers."""
    return synthetic_matches(k0, k1, np.random.default_rng(seed), seed, n, sigma=sigma, frac=frac, size=size)


def _rot_err(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(Rotation.from_matrix(Ra @ Rb.T).as_rotvec())))


def _front_fraction(c0, c1l, R, t, px0, px1) -> float:
    """Independent triangulation: closest points of the two rays, parameters > 0 on both."""
    o0, d0 = c0.rays(px0)
    o1, d1 = c1l.rays(px1)
    fr = 0
    for a, u, b, v in zip(o0 @ R.T + t, d0 @ R.T, o1, d1):
        M = np.array([u, -v]).T
        s, w = np.linalg.lstsq(M, b - a, rcond=None)[0]
        fr += (s > 0) and (w > 0)
    return fr / len(o0)


PAIRS = [("two-slit", "two-slit"), ("two-slit", "pencil"), ("pencil", "oblique"), ("pushbroom", "two-slit")]


@pytest.mark.parametrize("k0, k1", PAIRS + [("pinhole", "two-slit"), ("oblique", "pushbroom")])
def test_exact_matches_give_the_motion_with_its_metric_scale(k0, k1):
    c0, c1l, T, p0, p1, h0, h1, _ = _matches(k0, k1, 3, n=80)
    res = estimate_relative_pose(c0, c1l, p0, p1, rng=0)
    assert res, getattr(res, "message", "")
    np.testing.assert_allclose(res.R, T[:3, :3], atol=1e-7)
    np.testing.assert_allclose(res.t, T[:3, 3], atol=1e-7)  # |t| included: metric, not up to scale
    assert res.gauge is None  # fully observable: no flat direction is claimed (a rectified pair has one)
    assert res.inliers.all() and res.in_front.all()
    assert res.residuals.shape == (len(p0),) and res.residuals.max() < 1e-6
    np.testing.assert_allclose(res.matrix[:3, :3], res.R)


# one seeded run per pair kind: noise 1 px and 30 % outliers; success is judged against an oracle (the refinement
# `relative_pose` started at the true motion on the true inliers), as in benchmarks/bench_epipolar.py
# two-slit/two-slit allows 2: its synthetic pairs barely determine the motion (the oracle is 0.6-4.2 degrees and
# 27-229 % of |t| off), seed 3 is a falsy result ("no stable motion") and seed 4's translation is 3.67 |t| off
# against the criterion's 2.44 (2.19 with fit_threshold=3, the whole threshold; its rotation passes: 0.52 degrees)
@pytest.mark.parametrize("k0, k1, max_failures", [(k0, k1, 2 if (k0, k1) == ("two-slit", "two-slit") else 1)
                                                  for k0, k1 in PAIRS])
def test_noise_and_outliers_failure_rate(k0, k1, max_failures):
    failures, trials = [], 5
    for seed in range(trials):
        c0, c1l, T, p0, p1, h0, h1, good = _matches(k0, k1, seed, n=120, sigma=1.0, frac=0.3)
        # synthetic_matches puts the noise in image 1 only: its maximum-likelihood criterion is noise="image1"
        res = estimate_relative_pose(c0, c1l, p0, p1, rng=seed, residual_threshold=3.0, noise="image1")
        orc = relative_pose(c0, c1l, p0[good], p1[good], starts=0, init=RelativePose(T[:3, :3], T[:3, 3], 0.0))
        o_rot, o_t = _rot_err(orc.R, T[:3, :3]), np.linalg.norm(orc.t - T[:3, 3]) / np.linalg.norm(T[:3, 3])
        if not res:
            failures.append((seed, res.message))
            continue
        # never a pose looking backwards: the exact held-out points lie in front of both cameras under it
        assert _front_fraction(c0, c1l, res.R, res.t, h0[:40], h1[:40]) >= 0.5, seed
        rot = _rot_err(res.R, T[:3, :3])
        terr = np.linalg.norm(res.t - T[:3, 3]) / np.linalg.norm(T[:3, 3])
        if rot > 2 * o_rot + 0.25 or terr > 2 * o_t + 0.05:
            failures.append((seed, rot, o_rot, terr, o_t))
        # outliers are (mostly) rejected, inliers (mostly) kept
        assert (res.inliers & ~good).sum() <= 0.1 * (~good).sum() + 2, seed
        assert (res.inliers & good).sum() >= 0.8 * good.sum(), seed
    assert len(failures) <= max_failures, failures


@pytest.mark.parametrize("k0, k1, at_least", [("two-slit", "pencil", 10), ("pencil", "oblique", 12)])
def test_the_six_match_solver_finds_the_exact_motion_from_minimal_samples(k0, k1, at_least):
    """A local solver: from the default starting rotations, most exact 6-match samples give the motion to 1e-8;
    every root it reports solves the 6 equations (another root of the minimal problem is not an error)."""
    c0, c1l, T, p0, p1, *_ = _matches(k0, k1, 4, n=200)
    exact = 0
    for k in range(20):
        o0, d0 = c0.rays(p0[6 * k:6 * k + 6])
        o1, d1 = c1l.rays(p1[6 * k:6 * k + 6])
        hit = False
        for R0 in DEFAULT_ROTATIONS[:7]:  # the identity and the 10-degree starts (the 25 and 45 follow)
            R, t, rms, ok = solve_generalized_epipolar(o0, d0, o1, d1, R0=R0)
            if ok and rms < 1e-12:
                # a root: the generalized epipolar constraint holds for the 6 rays
                f = np.einsum("ij,ij->i", o0 @ R.T + t - o1, np.cross(d0 @ R.T, d1))
                assert np.abs(f).max() < 1e-10
                hit |= np.abs(R - T[:3, :3]).max() < 1e-8 and np.abs(t - T[:3, 3]).max() < 1e-8
        exact += hit
    assert exact >= at_least, exact


def test_the_model_scores_a_backwards_pose_as_all_outliers():
    c0, c1l, T, p0, p1, *_ = _matches("two-slit", "two-slit", 5, n=60)
    Model = GeneralizedEpipolarModel.for_cameras(c0, c1l)
    o0, d0 = c0.rays(p0)
    o1, d1 = c1l.rays(p1)
    data = (p0, p1, o0, d0, o1, d1)
    good = Model(T[:3, :3], T[:3, 3], c0.inverse_projection_matrix(), c1l.inverse_projection_matrix())
    assert np.all(good.residuals(*data) < 1e-6)
    # camera 0 pushed 20 units forward along its z (X1 = R (X0 - 20 ez) + t): the scene (depth 3-7) is behind it
    flip = Model(T[:3, :3], T[:3, 3] - 20 * T[:3, :3] @ np.array([0, 0, 1.0]), good.P0, good.P1)
    r = flip.residuals(*data)
    behind = ~cameras.epipolar.front_of_both(o0, d0, o1, d1, flip.R, flip.t)
    assert behind.any() and np.all(np.isinf(r[behind]))


def test_ransac_with_the_six_match_model_and_adaptive_stopping():
    c0, c1l, T, p0, p1, _, _, good = _matches("pencil", "oblique", 6, n=120, sigma=0.5, frac=0.2)
    Model = GeneralizedEpipolarModel.for_cameras(c0, c1l)
    o0, d0 = c0.rays(p0)
    o1, d1 = c1l.rays(p1)
    calls = []

    def counted(*subset):
        calls.append(1)
        return Model.from_estimate(*subset)

    model, inl = ransac(Model, (p0, p1, o0, d0, o1, d1), min_samples=6, residual_threshold=2.0, max_trials=5000,
                        rng=0, fit=counted)
    assert model
    # 20 % outliers: log(0.001) / log(1 - 0.8^6) ~ 23 samples suffice; the adaptive stop is far below the cap
    assert len(calls) < 500
    assert (inl & good).sum() >= 0.8 * good.sum() and (inl & ~good).sum() <= 0.2 * (~good).sum() + 2


@pytest.mark.parametrize("make_input, match", [
    (lambda p0, p1: (p0[:5], p1[:5]), "at least 6"),
    (lambda p0, p1: (np.repeat(p0[:1], 30, 0), np.repeat(p1[:1], 30, 0)), "distinct"),
    (lambda p0, p1: (np.where(np.arange(len(p0))[:, None] == 3, np.nan, p0), p1), "px0.*not finite"),
    (lambda p0, p1: (p0, np.where(np.arange(len(p1))[:, None] == 0, np.inf, p1)), "px1.*not finite"),
    (lambda p0, p1: (p0[:30], p1[:31]), "same number"),
    (lambda p0, p1: (p0[:, :1], p1), r"px0.*\(N, 2\)"),
    (lambda p0, p1: ("abc", p1), "px0"),
])
def test_bad_input_is_a_falsy_result_with_a_message(make_input, match):
    c0, c1l, T, p0, p1, *_ = _matches("two-slit", "pencil", 1, n=40)
    res = estimate_relative_pose(c0, c1l, *make_input(p0, p1))
    assert isinstance(res, EstimationFailure) and not res
    assert re.search(match, res.message), res.message


@pytest.mark.parametrize("k1", ["pinhole", "orthographic"])
def test_two_central_cameras_are_refused(k1):
    c0, c1 = make_camera("pinhole", 1, world=False), make_camera(k1, 2, world=False)
    res = estimate_relative_pose(c0, c1, np.random.default_rng(0).uniform(0, 40, (20, 2)),
                                 np.random.default_rng(1).uniform(0, 40, (20, 2)))
    assert not res and "central" in res.message


def test_bad_options_are_refused_with_the_choices():
    c0, c1l, T, p0, p1, *_ = _matches("two-slit", "pencil", 1, n=40)
    assert "'6pt', 'essential'" in estimate_relative_pose(c0, c1l, p0, p1, solver="7pt").message
    assert "residual_threshold" in estimate_relative_pose(c0, c1l, p0, p1, residual_threshold=-1).message
    for name, bad, want in (("max_leverage", "x", "a positive number"), ("stop_probability", "a", "in (0, 1)"),
                            ("stop_probability", 1.0, "in (0, 1)"), ("max_trials", "5", "an integer >= 1"),
                            ("min_trials", None, "an integer >= 0"), ("max_rounds", "3", "an integer >= 0"),
                            ("local_top", 0, "an integer >= 1"), ("max_pruned", True, "an integer >= 0")):
        res = estimate_relative_pose(c0, c1l, p0, p1, **{name: bad})  # each raised a TypeError or was taken
        assert not res and res.message.startswith(f"`{name}`: expected") and want in res.message, (name, res)
    for bad in ("3", None, True, [3.0]):  # not numbers: a falsy result naming the argument, no TypeError
        res = estimate_relative_pose(c0, c1l, p0, p1, residual_threshold=bad)
        assert not res and res.message.startswith("`residual_threshold`: expected a positive number") and \
            repr(bad) in res.message
    assert "cam1_local" in estimate_relative_pose(c0, "cam", p0, p1).message
    assert "max_leverage" in estimate_relative_pose(c0, c1l, p0, p1, max_leverage=0).message
    assert "final_iter" in estimate_relative_pose(c0, c1l, p0, p1, final_iter=0).message
    assert "max_pruned" in estimate_relative_pose(c0, c1l, p0, p1, max_pruned=1.5).message
    assert "`robust`: expected True or False, got 1.3" in estimate_relative_pose(c0, c1l, p0, p1, robust=1.3).message
    with pytest.raises(ValueError, match="'count' or 'msac'"):
        ransac(None, (p0,), min_samples=6, residual_threshold=1.0, score="l2")


def test_the_essential_solver_option_is_kept():
    c0, c1l, T, p0, p1, *_ = _matches("pencil", "oblique", 2, n=80, sigma=0.3, frac=0.1)
    res = estimate_relative_pose(c0, c1l, p0, p1, solver="essential", residual_threshold=1.0)
    assert res, getattr(res, "message", "")
    assert _rot_err(res.R, T[:3, :3]) < 1.0


def test_the_result_is_reproducible_from_the_seed():
    c0, c1l, T, p0, p1, *_ = _matches("two-slit", "pencil", 2, n=80, sigma=1.0, frac=0.3)
    a = estimate_relative_pose(c0, c1l, p0, p1, rng=7, residual_threshold=3.0)
    b = estimate_relative_pose(c0, c1l, p0, p1, rng=7, residual_threshold=3.0)
    np.testing.assert_array_equal(a.R, b.R)
    np.testing.assert_array_equal(a.inliers, b.inliers)


def test_nearly_parallel_rays_count_in_front_within_the_tolerance():
    # two rays 0.1 apart along x, camera 1's turned 1 mrad away: they diverge, so their closest points lie behind
    o0, d0 = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])
    o1 = np.array([[0.1, 0.0, 0.0]])
    d1 = np.array([[np.sin(1e-3), 0.0, np.cos(1e-3)]])
    R, t = np.eye(3), np.zeros(3)
    assert not cameras.epipolar.front_of_both(o0, d0, o1, d1, R, t)[0]
    assert cameras.epipolar.front_of_both(o0, d0, o1, d1, R, t, parallel_tol=2e-3)[0]
    assert not cameras.epipolar.front_of_both(o0, d0, o1, d1, R, t, parallel_tol=5e-4)[0]
    # rays pointing opposite ways (a motion looking backwards) stay behind whatever the tolerance
    assert not cameras.epipolar.front_of_both(o0, d0, o1, -d1, R, t, parallel_tol=0.5)[0]
    # converging rays meet in front (z = 0.1 / tan(1 mrad) = 100) with or without it
    assert cameras.epipolar.front_of_both(o0, d0, o1, d1 * [-1, 1, 1], R, t)[0]


def test_sampson_leverage_is_the_hat_diagonal_in_any_parametrization():
    c0, c1l, T, p0, p1, *_ = _matches("two-slit", "pencil", 3, n=40, sigma=0.5)
    P0, P1 = c0.inverse_projection_matrix(), c1l.inverse_projection_matrix()
    h = cameras.epipolar.sampson_leverage(P0, P1, p0, p1, T[:3, :3], T[:3, 3])
    # independent: rotation vector *after* the motion and t in millimetres, a forward-difference Jacobian
    # of the Sampson distances written from the fundamental matrix of the moved camera
    def samp(q):
        Tq = np.eye(4)
        Tq[:3, :3] = T[:3, :3] @ Rotation.from_rotvec(q[:3]).as_matrix()
        Tq[:3, 3] = T[:3, 3] + q[3:] / 1000.0
        F = cameras.epipolar.fundamental_matrix(c0, c1l.transformed(np.linalg.inv(Tq)))
        return cameras.epipolar.sampson_residuals(F, p0, p1) * np.sign(
            cameras.epipolar.algebraic_residuals(F, p0, p1))
    J = np.stack([(samp(e * 1e-6) - samp(-e * 1e-6)) / 2e-6 for e in np.eye(6)], axis=1)
    expected = np.einsum("ij,ji->i", J, np.linalg.pinv(J))
    np.testing.assert_allclose(h, expected, atol=2e-3)
    assert np.all((h >= -1e-9) & (h <= 1 + 1e-9)) and abs(h.sum() - 6) < 1e-6


def test_the_leverage_step_is_bounded_and_the_pose_holds_without_it():
    # two-slit pair, 0.5 px noise, 40 % outliers: the setup where an outlier of leverage ~1 once got inside the
    # 1.5 px threshold (it moved |t| by several times the baseline); the estimator now keeps the 3 best distinct
    # basins of RANSAC and that outlier is no inlier of the pose it returns, with or without the leverage step
    c0, c1l, T, p0, p1, _, _, good = _matches("two-slit", "two-slit", 4, n=200, sigma=0.5, frac=0.4)

    def t_err(res):
        return np.linalg.norm(res.t - T[:3, 3]) / np.linalg.norm(T[:3, 3])

    kept = estimate_relative_pose(c0, c1l, p0, p1, rng=4, residual_threshold=1.5, max_leverage=1.0, noise="image1")
    assert kept and not kept.left_out.any()
    assert t_err(kept) < 0.5 and _rot_err(kept.R, T[:3, :3]) < 1.0 and not (kept.inliers & ~good).any()
    # a bound below every leverage still leaves out only matches above 6x the mean leverage 6 / n (~0.3 with
    # these ~120 inliers): none here, so the result is the one without the leverage step
    low = estimate_relative_pose(c0, c1l, p0, p1, rng=4, residual_threshold=1.5, max_leverage=0.01, max_pruned=3,
                                 noise="image1")
    assert low and not low.left_out.any() and _rot_err(low.R, kept.R) < 1e-9
    # with 600 matches (~360 inliers, 6x the mean leverage ~0.1) it leaves out some: at most max_pruned and at
    # most 5 % of the inliers, and the pose stays right
    c0, c1l, T, p0, p1, _, _, good = _matches("two-slit", "two-slit", 4, n=600, sigma=0.5, frac=0.4)
    low = estimate_relative_pose(c0, c1l, p0, p1, rng=4, residual_threshold=1.5, max_leverage=0.01, max_pruned=3,
                                 noise="image1")
    assert low and 1 <= low.left_out.sum() <= min(3, 0.05 * low.inliers.sum())
    assert t_err(low) < 0.5 and _rot_err(low.R, T[:3, :3]) < 1.0


def test_mixture_weights_are_the_posterior_inlier_probability():
    from scipy.stats import halfnorm

    from cameras.epipolar.relpose import _mixture_weights

    rng = np.random.default_rng(23)
    thr = 3.0  # sigma 1
    inl = np.abs(rng.normal(0.0, 1.0, 1000))
    # 400 outliers: 100 below the threshold (uniformly: a chance rate of 0.25), the rest above or behind
    out = np.concatenate([rng.uniform(0, thr, 100), rng.uniform(thr, 40, 250), np.full(50, np.inf)])
    r = np.concatenate([inl, out])
    w = _mixture_weights(r, thr, 0.25)
    assert np.all(w[r >= thr] == 0) and np.all((w >= 0) & (w <= 1))
    # Bayes' rule with the true inlier share (1000 of 1400; the function finds it on a grid of step 0.04)
    eps = 1000 / 1400
    g = halfnorm.pdf(r[r < thr], scale=1.0)
    expected = eps * g / (eps * g + (1 - eps) * 0.25 / thr)
    np.testing.assert_allclose(w[r < thr], expected, atol=0.03)
    # a residual at 2.8 sigma (a near miss inside the threshold) weighs far less than one at 0.5 sigma
    w_at = _mixture_weights(np.array([0.5, 2.8] + list(r)), thr, 0.25)[:2]
    assert w_at[0] > 0.9 and w_at[1] < 0.4
    # without outliers the share is the grid's top and every weight of r < 2 sigma stays above 0.95
    w0 = _mixture_weights(inl, thr, 0.25)
    assert w0[inl < 2.0].min() > 0.95


def test_the_reweighted_stage_can_be_switched_off():
    # two-slit/pencil, 1 px noise in image 1, 30 % uniform outliers (no near misses): both stages find the motion
    # and the reweighting moves it little (uniform outliers rarely fall inside the threshold); compared on the same
    # fitting set, the whole threshold (by default steps 2-3 fit below 2/3 of it and step 4 weighs all inliers)
    c0, c1l, T, p0, p1, _, _, good = _matches("two-slit", "pencil", 6, n=200, sigma=1.0, frac=0.3)
    got = []
    for robust in (True, False):
        res = estimate_relative_pose(c0, c1l, p0, p1, rng=0, residual_threshold=3.0, robust=robust,
                                     fit_threshold=3.0)
        assert res, res.message
        assert _rot_err(res.R, T[:3, :3]) < 1.0 and np.linalg.norm(res.t - T[:3, 3]) < 0.3 * np.linalg.norm(T[:3, 3])
        assert (res.inliers & good).sum() >= 0.9 * good.sum()
        got.append(res)
    assert _rot_err(got[0].R, got[1].R) < 0.1
    res = estimate_relative_pose(c0, c1l, p0, p1, rng=0, residual_threshold=3.0)  # the default fitting set
    assert res and _rot_err(res.R, T[:3, :3]) < 1.0 and _rot_err(res.R, got[0].R) < 0.5


def test_a_motion_the_reweighting_pulls_off_its_inliers_is_a_falsy_result():
    # two-slit/two-slit seed 3 (of test_noise_and_outliers_failure_rate): the best motion of steps 1-3 is 5 degrees
    # off (the oracle 0.6) and its reweighted fit keeps none of its 62 inliers; without step 4 that motion is
    # returned (a wrong pose), with it the result says the motion is not stable
    c0, c1l, T, p0, p1, *_ = _matches("two-slit", "two-slit", 3, n=120, sigma=1.0, frac=0.3)
    res = estimate_relative_pose(c0, c1l, p0, p1, rng=3, residual_threshold=3.0, noise="image1")
    assert not res and res.message.startswith("no stable motion: the best one explains 62 of 120 matches")
    off = estimate_relative_pose(c0, c1l, p0, p1, rng=3, residual_threshold=3.0, noise="image1", robust=False)
    assert off and _rot_err(off.R, T[:3, :3]) > 3.0


@pytest.mark.parametrize("kind", ["two-slit", "pencil"])
def test_a_rectified_pair_reports_the_shared_line_as_a_gauge(kind):
    """All rays of a rectified (pencil-of-planes) pair meet one line: moving camera 1 along it keeps every pair
    of corresponding rays in their plane, so the translation along it is unobservable (a review found a
    "metric" t 75-600 % off on exact matches). The estimate says so: the gauge is the line's direction."""
    from cameras.epipolar import stereo_partner

    c0 = cameras.look_at(kind, [0, 0, 4], [0, 0, 0], width=320, height=240)
    c1 = stereo_partner(c0, 0.4)
    (l0, M0), (l1, M1) = c0.local(), c1.local()
    rng = np.random.default_rng(3)
    px0 = rng.uniform([0, 0], [320, 240], (300, 2))
    o, d = c0.rays(px0)
    px1 = c1.project(o + rng.uniform(2, 6, (300, 1)) * d)
    res = estimate_relative_pose(l0, l1, px0, px1)
    T = np.linalg.inv(M1) @ M0  # camera 1 from camera 0, the pose's convention
    if not res:  # the estimate sat at zero translation (every point of the line fits): said, not a wrong pose
        assert "no translation" in res.message and "do not determine it" in res.message, res.message
        return
    assert res.gauge is not None
    t_true = T[:3, 3]
    assert abs(abs(res.gauge @ t_true) - np.linalg.norm(t_true)) < 1e-6  # the truth lies along the gauge
    def off(t):
        return t - (t @ res.gauge) * res.gauge

    assert np.linalg.norm(off(res.t) - off(t_true)) < 1e-6  # and agrees off it
    assert np.degrees(np.arccos(np.clip((np.trace(res.R.T @ T[:3, :3]) - 1) / 2, -1, 1))) < 1e-4


def test_algebraic_roots_of_an_exact_sample_hold_the_motion():
    # PoseLib's generalized 6-point solver (all real roots at once) on 6 exact matches of a two-slit/pencil pair:
    # the true motion is among the roots kept in front of the sample's cameras
    from cameras.epipolar.relpose import _algebraic_roots

    c0, c1l, T, p0, p1, _, _, _ = _matches("two-slit", "pencil", 3, n=40)
    o0, d0 = c0.rays(p0[:6])
    o1, d1 = c1l.rays(p1[:6])
    Rs, ts, owner = _algebraic_roots(o0[None], d0[None], o1[None], d1[None], np.zeros((1, 6)))
    assert len(Rs) >= 1 and np.all(owner == 0)
    err = [_rot_err(R, T[:3, :3]) + np.linalg.norm(t - T[:3, 3]) for R, t in zip(Rs, ts)]
    assert min(err) < 1e-6


def test_samples_without_a_local_root_are_solved_algebraically(monkeypatch):
    # the local 6-match solver (Newton from the starting rotations) finds no root on some pairs (a nearly central
    # camera with a large baseline: spurious exact roots of the minimal system catch every start more than a few
    # degrees off); such a batch, while RANSAC has no motion, goes to the algebraic solver. Made to find none
    # here, the estimate still holds
    import cameras.epipolar.relpose as rp

    real = rp.GeneralizedEpipolarModel.for_cameras.__func__
    calls = {"local": 0, "algebraic": 0}

    def no_local_roots(cls, *a, **k):
        Bound = real(cls, *a, **k)
        solve = Bound.solve_samples.__func__

        def solve_samples(klass, o0, d0, o1, d1, parallel_tol=0.0, prior=None):
            Rs, ts, owner, rms = solve(klass, o0, d0, o1, d1, parallel_tol, prior)
            if prior is None:  # the unguided batches: no root at all
                calls["local"] += 1
                return Rs[:0], ts[:0], owner[:0], rms[:0]
            return Rs, ts, owner, rms

        Bound.solve_samples = classmethod(solve_samples)
        return Bound

    algebraic = rp._algebraic_roots

    def counted(*a):
        calls["algebraic"] += 1
        return algebraic(*a)

    monkeypatch.setattr(rp.GeneralizedEpipolarModel, "for_cameras", classmethod(no_local_roots))
    monkeypatch.setattr(rp, "_algebraic_roots", counted)
    c0, c1l, T, p0, p1, _, _, _ = _matches("pencil", "oblique", 5, n=100, sigma=0.5, frac=0.2)
    res = estimate_relative_pose(c0, c1l, p0, p1, rng=0, residual_threshold=1.5)
    assert res, getattr(res, "message", "")
    # until RANSAC has a motion (afterwards the samples start about it)
    assert 1 <= calls["algebraic"] <= calls["local"]
    assert _rot_err(res.R, T[:3, :3]) < 0.5 and np.linalg.norm(res.t - T[:3, 3]) < 0.1 * np.linalg.norm(T[:3, 3])


def test_identical_matches_count_once():
    # every match three times, shuffled: the same motion, and the per-match arrays cover all 3N matches (copies
    # agree); without the deduplication copies would count thrice in every score
    c0, c1l, T, p0, p1, _, _, _ = _matches("two-slit", "pencil", 4, n=80, sigma=0.5, frac=0.2)
    once = estimate_relative_pose(c0, c1l, p0, p1, rng=0, residual_threshold=1.5)
    idx = np.random.default_rng(2).permutation(np.repeat(np.arange(len(p0)), 3))
    thrice = estimate_relative_pose(c0, c1l, p0[idx], p1[idx], rng=0, residual_threshold=1.5)
    assert once and thrice
    assert _rot_err(thrice.R, once.R) < 0.05 and np.linalg.norm(thrice.t - once.t) < 0.01 * np.linalg.norm(once.t)
    assert thrice.inliers.shape == thrice.residuals.shape == thrice.in_front.shape == (3 * len(p0),)
    for j in range(len(p0)):  # the three copies of match j share their flags and residual
        copies = np.flatnonzero(idx == j)
        assert len(set(thrice.inliers[copies])) == 1 and np.ptp(thrice.residuals[copies]) == 0


def test_copies_of_a_few_matches_are_no_evidence():
    # 10 random (unrelated) matches and 90 copies of 2 of them: a 6-match root fits its sample exactly and the
    # copies of its matches looked like 96 inliers; counted once, nothing beyond the sample confirms it
    c0, c1l, _, _, _, _, _, _ = _matches("two-slit", "pencil", 4, n=10)
    rng = np.random.default_rng(3)
    q0, q1 = rng.uniform(0, [640, 480], (10, 2)), rng.uniform(0, [640, 480], (10, 2))
    h0, h1 = np.concatenate([q0, np.repeat(q0[:2], 45, 0)]), np.concatenate([q1, np.repeat(q1[:2], 45, 0)])
    res = estimate_relative_pose(c0, c1l, h0, h1, rng=0)
    assert not res and "the 10 distinct matches of the 100 given" in res.message, getattr(res, "message", "")


@pytest.mark.parametrize("k0, k1, seed, n, sigma", [
    ("pinhole", "two-slit", 3, 300, 1.0), ("two-slit", "pencil", 5, 200, 0.5), ("orthographic", "pencil", 2, 300, 1.0)])
def test_the_reported_uncertainty_matches_the_scatter_over_noise_draws(k0, k1, seed, n, sigma):
    # one geometry (random_relpose_problem, exact pixels), 16 draws of Gaussian noise in both images: the rms
    # rotation and translation errors of the estimates against the rms the estimate predicts (its first-order
    # sandwich covariance). An rms over 16 draws is within 10-20 % of its expectation (3 dof, or 1 when one
    # direction dominates); measured with these 16: predicted / actual 1.14, 1.22, 0.98 (rotation) and 1.32, 1.55,
    # 0.93 (translation). A covariance off by sigma instead of sigma^2, or in degrees, would be far out.
    from conftest import random_relpose_problem

    P = random_relpose_problem(k0, k1, np.random.default_rng(seed), n, sigma=0.0)
    R0, t0 = P["T"][:3, :3], P["T"][:3, 3]
    g = np.random.default_rng(1)
    er, et, pr, pt, sg = [], [], [], [], []
    for _ in range(16):
        px0 = P["px0"] + g.normal(0, sigma, P["px0"].shape)
        px1 = P["px1"] + g.normal(0, sigma, P["px1"].shape)
        res = estimate_relative_pose(P["c0"], P["c1"], px0, px1, residual_threshold=max(1.5, 3 * sigma))
        assert res, res.message
        e = res.t - t0
        if res.gauge is not None:  # the orthographic camera's rays: no variance along them, none measured
            assert np.abs(res.covariance[3:, 3:] @ res.gauge).max() < 1e-12 * np.abs(res.covariance).max()
            e = e - (e @ res.gauge) * res.gauge
        er.append(_rot_err(res.R, R0))
        et.append(np.linalg.norm(e))
        pr.append(res.rotation_std_deg)
        pt.append(res.translation_std)
        sg.append(res.sigma)
    assert (k0 == "orthographic") == (res.gauge is not None)
    rms_r, rms_t = np.sqrt(np.mean(np.square(er))), np.sqrt(np.mean(np.square(et)))
    assert 0.5 < np.median(pr) / rms_r < 2.0, (np.median(pr), rms_r)
    assert 0.5 < np.median(pt) / rms_t < 2.0, (np.median(pt), rms_t)
    assert abs(np.median(sg) / sigma - 1) < 0.1, np.median(sg)


def test_exact_matches_report_no_uncertainty_and_the_covariance_is_symmetric():
    c0, c1l, T, p0, p1, _, _, _ = _matches("two-slit", "pencil", 4, n=80)
    res = estimate_relative_pose(c0, c1l, p0, p1)
    assert res and res.sigma < 1e-6 and res.rotation_std_deg < 1e-6 and res.translation_std < 1e-6
    noisy = estimate_relative_pose(c0, c1l, p0 + np.random.default_rng(0).normal(0, 0.5, p0.shape), p1)
    C = noisy.covariance
    assert C.shape == (6, 6) and np.allclose(C, C.T) and np.linalg.eigvalsh(C).min() > 0
    assert 0 < noisy.rotation_std_deg < 5 and 0 < noisy.translation_std < np.linalg.norm(T[:3, 3])


def test_noise_sigma_of_residuals_cut_at_the_threshold():
    from cameras.epipolar.relpose import _noise_sigma

    rng = np.random.default_rng(0)
    for s, thr in ((1.0, 3.0), (1.0, 2.0), (0.5, 1.5), (2.0, np.inf)):
        r = np.abs(rng.normal(0, s, 20000))
        assert abs(_noise_sigma(r[r < thr], thr) / s - 1) < 0.03, (s, thr)
    assert _noise_sigma(np.zeros(10), 1.5) == 0.0
    assert _noise_sigma(rng.uniform(0.5, 1.5, 100), 1.5) == np.inf  # no cut Gaussian has this median
    s = [_noise_sigma(np.full(3, m), 1.5) for m in (0.5, 0.7, 0.74, 0.749, 0.75)]  # grows to inf at thr / 2
    assert all(a < b for a, b in zip(s, s[1:])) and s[-1] == np.inf


def test_pose_covariance_sandwich_agrees_with_the_noise_model_and_refuses_bad_input():
    # Gaussian noise of 0.7 px in both images on true matches, 600 of them: the sandwich covariance from the
    # residuals (no noise model) and sigma^2 (J^T J)^-1 with the true sigma describe the same scatter; an
    # estimate of 0.7 / 1.4 = half the noise gives a quarter of the covariance
    from conftest import random_relpose_problem

    from cameras.epipolar import pose_covariance

    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(5), 600, sigma=0.7)
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    R, t = P["T"][:3, :3], P["T"][:3, 3]
    model = pose_covariance(P0, P1, P["px0"], P["px1"], R, t, sigma=0.7)
    sandwich = pose_covariance(P0, P1, P["px0"], P["px1"], R, t)
    assert np.trace(sandwich[:3, :3]) / np.trace(model[:3, :3]) == pytest.approx(1.0, abs=0.2)
    assert np.trace(sandwich[3:, 3:]) / np.trace(model[3:, 3:]) == pytest.approx(1.0, abs=0.2)
    assert np.allclose(pose_covariance(P0, P1, P["px0"], P["px1"], R, t, sigma=0.35), model / 4)
    for bad in (-1.0, np.nan, np.inf, "1", True):
        with pytest.raises(ValueError, match="`sigma`: expected a finite number >= 0"):
            pose_covariance(P0, P1, P["px0"], P["px1"], R, t, sigma=bad)
    with pytest.raises(ValueError, match="N >= 6, got 5 and 5"):
        pose_covariance(P0, P1, P["px0"][:5], P["px1"][:5], R, t, sigma=1.0)


def test_wild_pixels_far_outside_the_image_are_outliers_not_the_scale():
    # 10 % of image-1 pixels at +-1e12 (a broken matcher): they are outliers; the check for a motion without
    # translation measured the retinas' extent over all matches, so their ray origins set the scale and the call
    # was a falsy "no translation" (a review); over the inliers it holds the motion
    from conftest import random_relpose_problem

    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(12), 300, sigma=0.5)
    p1 = P["px1"].copy()
    rng = np.random.default_rng(0)
    bad = rng.random(300) < 0.1
    p1[bad] = rng.choice([-1e12, 1e12], (int(bad.sum()), 2))
    res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], p1)
    clean = estimate_relative_pose(P["c0"], P["c1"], P["px0"][~bad], P["px1"][~bad])
    assert res and clean, getattr(res, "message", "")
    assert not res.inliers[bad].any()
    assert _rot_err(res.R, P["T"][:3, :3]) < 3 * res.rotation_std_deg + 0.05
    assert _rot_err(res.R, clean.R) < 0.01 and np.linalg.norm(res.t - clean.t) < 0.01 * np.linalg.norm(clean.t)

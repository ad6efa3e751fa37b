"""estimate_relative_pose on cameras drawn over each kind's family: large turns, the orthographic gauge, failures
with a reason, noise in both images, LinearCamera.local(), and RANSAC's trial count."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import random_camera, random_relpose_problem, random_rigid
from scipy.spatial.transform import Rotation

import cameras
from cameras.epipolar import estimate_relative_pose, ransac
from cameras.epipolar.refine import sampson_distances


def _rot_err(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(Rotation.from_matrix(Ra @ Rb.T).as_rotvec())))


def test_ransac_count_with_a_tiny_inlier_ratio_is_no_overflow():
    # the best sample explains 1 of 1000 matches: w^6 = 1e-18 rounds 1 - w^6 to 1, and log(1) = 0 made the count
    # inf (OverflowError in int()); the count is now capped at max_trials
    class One:
        def __init__(self, x):
            self.x = x

        @classmethod
        def from_estimate(cls, x):
            return cls(x[0])

        def residuals(self, x):
            return np.where(x == self.x, 0.0, 10.0)

    calls = []
    model, inl = ransac(One, (np.arange(1000.0),), min_samples=6, residual_threshold=1.0, max_trials=40,
                        fit=lambda x: calls.append(1) or One.from_estimate(x))
    assert len(calls) == 41 and inl.sum() == 1  # 40 samples, then the refit on the consensus set


def test_local_frame_is_rigid_and_gives_the_relative_pose():
    # a problem in local frames (X1 = T X0), both cameras then placed in a world frame by a random rigid W
    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(5), 60)
    W = random_rigid(np.random.default_rng(6))
    c0w, c1w = P["c0"].transformed(W), P["c1"].transformed(W @ np.linalg.inv(P["T"]))
    (l0, F0), (l1, F1) = c0w.local(), c1w.local()
    for F, loc, cw in ((F0, l0, c0w), (F1, l1, c1w)):
        np.testing.assert_allclose(F[:3, :3].T @ F[:3, :3], np.eye(3), atol=1e-12)  # rigid: no scale
        assert np.linalg.det(F[:3, :3]) > 0
        np.testing.assert_allclose(loc.normal, [0, 0, 1], atol=1e-12)  # looks along local +z
        px = np.array([[10.0, 20.0], [100.0, 50.0]])
        o, d = loc.rays(px)
        ow, dw = cw.rays(px)
        np.testing.assert_allclose(o @ F[:3, :3].T + F[:3, 3], ow, atol=1e-9)  # the same rays, in F
        np.testing.assert_allclose(d @ F[:3, :3].T, dw, atol=1e-9)
    # the documented convention: inv(F1) @ F0 is the motion X1 = T X0 the problem was built with
    np.testing.assert_allclose(np.linalg.inv(F1) @ F0, P["T"], atol=1e-9)
    res = estimate_relative_pose(l0, l1, P["px0"], P["px1"], rng=0)
    assert res, res.message
    np.testing.assert_allclose(res.matrix, np.linalg.inv(F1) @ F0, atol=1e-7)


def test_a_large_turn_is_found_not_a_confident_wrong_pose():
    # two-slit / pencil turned by 22 degrees, exact matches, 40 % outliers: with the old starts (identity and 10
    # degrees) Newton reached other roots 27-50 degrees off from every exact sample and the pipeline returned a
    # pose 15 degrees off with 18 inliers after 5000 samples (43 s)
    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(1010), 200, frac=0.4, max_turn_deg=50)
    assert P["theta_deg"] > 20
    res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"], rng=0, residual_threshold=1.5)
    assert res, res.message
    # within 0.5 degrees: image 0 is 320 px wide, image 1 1024, so 47 near misses (3-10 px in image 1) lie within
    # 1.5 px of the truth by the symmetric distance (an image-0 shift of 1-3 px explains them) and bias it by 0.3
    assert _rot_err(res.R, P["T"][:3, :3]) < 0.5
    assert res.inliers[P["good"]].mean() > 0.95 and res.trials < 1000


@pytest.mark.parametrize("k0, k1", [("orthographic", "two-slit"), ("pencil", "orthographic")])
def test_orthographic_translation_gauge_is_reported_not_guessed(k0, k1):
    P = random_relpose_problem(k0, k1, np.random.default_rng(7), 150, sigma=0.0)
    T = P["T"]
    res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"], rng=0)
    assert res, res.message
    g = res.gauge
    assert g is not None and abs(np.linalg.norm(g) - 1) < 1e-12
    # the orthographic camera's ray direction in camera 1's frame (independent: from the cameras themselves)
    d = (P["c0"] if k0 == "orthographic" else P["c1"]).centre[:3]
    d = T[:3, :3] @ d if k0 == "orthographic" else d
    assert abs(abs(g @ d) / np.linalg.norm(d) - 1) < 1e-9
    assert abs(res.t @ g) < 1e-9  # the representative orthogonal to the gauge
    err = res.t - T[:3, 3]
    np.testing.assert_allclose(err - (err @ g) * g, 0, atol=1e-7)  # exact up to the gauge
    assert _rot_err(res.R, T[:3, :3]) < 1e-6
    # any shift along the gauge fits: the exact matches' Sampson distances do not move
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    for s in (0.5, 10.0):
        assert sampson_distances(P0, P1, P["px0"], P["px1"], res.R, res.t + s * g).max() < 1e-6


def test_orthographic_pair_with_noise_answers_fast():
    # before: "RANSAC found no motion ... 5000 trials" after 15-45 s at >= 0.5 px (no 6-match root: rank 5)
    P = random_relpose_problem("orthographic", "oblique", np.random.default_rng(3), 200, sigma=1.0, frac=0.3)
    res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"], rng=0, residual_threshold=3.0)
    assert res, res.message
    assert res.trials < 500 and _rot_err(res.R, P["T"][:3, :3]) < 1.0


@pytest.mark.parametrize("k0, k1", [("pinhole", "orthographic"), ("orthographic", "orthographic")])
def test_two_central_cameras_fail_with_the_reason(k0, k1):
    rng = np.random.default_rng(2)
    c0, c1 = random_camera(k0, rng), random_camera(k1, rng)
    px = rng.uniform(0, 200, (30, 2))
    res = estimate_relative_pose(c0, c1, px, px + 1.0)
    assert not res and "central" in res.message and "scale" not in res.message.lower() or "t up to scale" in \
        res.message


def test_matches_of_no_common_scene_fail_with_a_reason():
    # pixels paired at random: no motion explains them; falsy with a reason, not a pose
    rng = np.random.default_rng(4)
    c0, c1 = random_camera("two-slit", rng), random_camera("oblique", rng)
    px0 = rng.uniform([0, 0], [c0.width, c0.height], (150, 2))
    px1 = rng.uniform([0, 0], [c1.width, c1.height], (150, 2))
    res = estimate_relative_pose(c0, c1, px0, px1, rng=0, max_trials=300)
    assert not res
    assert re.search("no confident motion|no motion stands out|found no motion", res.message), res.message


def test_symmetric_sampson_is_the_first_order_distance_in_both_images():
    P = random_relpose_problem("pushbroom", "pencil", np.random.default_rng(9), 30, sigma=2.0)
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    R, t = P["T"][:3, :3], P["T"][:3, 3]
    # independent: q from the 6x6 fundamental matrix of the moved camera, its 4D gradient by central differences
    F = cameras.epipolar.fundamental_matrix(P["c0"], P["c1"].transformed(np.linalg.inv(P["T"])))

    def q(u0, u1):
        a = cameras.projection.lift(np.concatenate([u0, np.ones((len(u0), 1))], 1))
        b = cameras.projection.lift(np.concatenate([u1, np.ones((len(u1), 1))], 1))
        return np.einsum("ni,ij,nj->n", a, F, b)

    u0, u1, h = P["px0"], P["px1"], 1e-4
    grads = []
    for k in range(4):
        e = np.zeros((len(u0), 4))
        e[:, k] = h
        grads.append((q(u0 + e[:, :2], u1 + e[:, 2:]) - q(u0 - e[:, :2], u1 - e[:, 2:])) / (2 * h))
    expected = np.abs(q(u0, u1)) / np.linalg.norm(np.stack(grads, 1), axis=1)
    np.testing.assert_allclose(sampson_distances(P0, P1, u0, u1, R, t), expected, rtol=1e-5)
    one_sided = np.abs(q(u0, u1)) / np.linalg.norm(np.stack(grads[2:], 1), axis=1)
    np.testing.assert_allclose(sampson_distances(P0, P1, u0, u1, R, t, symmetric=False), one_sided, rtol=1e-5)


def test_bad_noise_option_is_refused_with_the_choices():
    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(0), 30)
    res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"], noise="left")
    assert not res and "'both', 'image1'" in res.message


def _exact_samples(k0, k1, seed, count):
    """``count`` random minimal samples (rays) of an exact problem of ``random_relpose_problem`` and its motion."""
    rng = np.random.default_rng(seed)
    P = random_relpose_problem(k0, k1, rng, 300)
    o0, d0 = P["c0"].rays(P["px0"])
    o1, d1 = P["c1"].rays(P["px1"])
    Model = cameras.epipolar.GeneralizedEpipolarModel
    idx = np.argpartition(rng.random((count, 300)), 5, axis=1)[:, :6]
    return P, Model, (o0[idx], d0[idx], o1[idx], d1[idx])


def _hits(P, Rs, owner, count):
    return sum(bool(np.any(np.abs(Rs[owner == b] - P["T"][:3, :3]).max(axis=(1, 2)) < 1e-6)) for b in range(count))


def test_variable_projection_reaches_the_roots_of_a_large_baseline():
    # pushbroom/pencil, a 19 degree turn and a baseline of 0.89 of the depth (seed 413 of the survey of exact
    # samples in relpose.VARPRO_STARTS' comment): of these 16 samples, the joint Newton from t = 0 (35 rotations)
    # reaches the true root for 2, with the variable-projection starts too for 15 (measured when it was written;
    # the survey's 32 samples of that problem: 5 and 30)
    P, Model, rays = _exact_samples("pushbroom", "pencil", 413, 16)
    assert P["baseline"] > 0.5
    joint = Model.for_cameras(P["c0"], P["c1"], rotations=cameras.epipolar.DEFAULT_ROTATIONS)
    both = Model.for_cameras(P["c0"], P["c1"], rotations=cameras.epipolar.DEFAULT_ROTATIONS, varpro_starts=21)
    Rj, tj, oj, rmsj = joint.solve_samples(*rays)
    Rb, tb, ob, rmsb = both.solve_samples(*rays)
    assert _hits(P, Rj, oj, 16) <= 6 and _hits(P, Rb, ob, 16) >= 10
    # every root reported solves its sample's 6 equations (another root of the minimal problem is no error)
    assert rmsb.max() < 1e-8 and rmsj.max() < 1e-8


def test_samples_solved_in_one_batch_give_the_roots_of_one_at_a_time():
    P, Model, rays = _exact_samples("two-slit", "oblique", 7, 5)
    M = Model.for_cameras(P["c0"], P["c1"], rotations=cameras.epipolar.DEFAULT_ROTATIONS, varpro_starts=21)
    Rs, ts, owner, _ = M.solve_samples(*rays)
    for b in range(5):
        one = M.from_estimate(np.zeros((6, 2)), np.zeros((6, 2)), *(x[b] for x in rays))
        single = [R for R, _ in (one._candidates or [(one.R, one.t)])] if one else []
        batch = Rs[owner == b]
        assert len(single) == len(batch)
        for R in single:  # the same roots (the batch holds each once; to Newton's tolerance)
            assert np.abs(batch - R).max(axis=(1, 2)).min() < 1e-9


@pytest.mark.parametrize("k0, k1, seed", [("pinhole", "pushbroom", 503), ("two-slit", "pushbroom", 1112)])
def test_the_fitting_set_leaves_out_the_near_misses_of_the_outer_band(k0, k1, seed):
    # Two trials of benchmarks/bench_relpose.py on its tuning seeds (`--seed0 0 --fracs 0.4`: trial i of pair p
    # has seed 100 i + p and sampler seed i), 40 % outliers, half of them near misses, 100 matches. They are among
    # the 9 of 216 tuning trials that the default fitting set (2/3 of the threshold) turns from a failure into a
    # success (2 go the other way; with step 3's confirmation of high-leverage matches, whose level is the fitting
    # threshold too): a regression guard for the default, not the evidence for it (that is the benchmark).
    # The reference is the benchmark's oracle: symmetric Sampson least squares from the truth on the true matches.
    from cameras.epipolar.refine import refine_sampson

    rng = np.random.default_rng(seed)
    n, sigma = int(rng.choice([30, 100, 300, 1000, 2000])), float(rng.choice([0.5, 1, 2]))
    frac = float(rng.choice([0.4]))  # draws as the benchmark does with --fracs 0.4
    P = random_relpose_problem(k0, k1, rng, n, sigma=sigma, frac=frac)
    thr, T, good = max(1.5, 3 * sigma), P["T"], P["good"]
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    R, t, _ = refine_sampson(P0, P1, P["px0"][good], P["px1"][good], T[:3, :3], T[:3, 3], symmetric=True,
                             max_iter=200)
    o_rot, o_t = _rot_err(R, T[:3, :3]), np.linalg.norm(t - T[:3, 3]) / np.linalg.norm(T[:3, 3])
    ok = []
    for fit in (None, thr):  # None: the default, 2/3 of the threshold
        res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"], rng=seed // 100,
                                     residual_threshold=thr, fit_threshold=fit)
        assert res, res.message
        rot, terr = _rot_err(res.R, T[:3, :3]), np.linalg.norm(res.t - T[:3, 3]) / np.linalg.norm(T[:3, 3])
        ok.append(rot <= 2 * o_rot + 0.25 and terr <= 2 * o_t + 0.05)
    assert ok == [True, False], (o_rot, o_t)


@pytest.mark.parametrize("k0, k1, seed", [("oblique", "oblique", 4620), ("pinhole", "pencil", 3304)])
def test_high_leverage_near_misses_are_left_out_when_the_others_do_not_confirm_them(k0, k1, seed, monkeypatch):
    # Two trials of the 2 px / 40 % development set of benchmarks/bench_relpose.py (`relpose_failures.py --trials
    # 60 --seed0 0 --sigmas 2 --fracs 0.4 --well-posed-only`: seed 100 i + p, sampler seed i; 1000-2000 matches).
    # Without step 3's confirmation a handful of near misses with leverage far above the true matches' bend the
    # fit 0.4-0.9 deg off (oracle 0.03-0.11 deg); with it they are left out and the estimate passes. A regression
    # guard of the step, not the evidence for it (that is the benchmark). Reference: the benchmark's oracle.
    from cameras.epipolar import relpose
    from cameras.epipolar.refine import refine_sampson

    rng = np.random.default_rng(seed)
    n, sigma = int(rng.choice([30, 100, 300, 1000, 2000])), float(rng.choice([2.0]))
    P = random_relpose_problem(k0, k1, rng, n, sigma=sigma, frac=float(rng.choice([0.4])))
    thr, T, good = 3 * sigma, P["T"], P["good"]
    P0, P1 = P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix()
    R, t, _ = refine_sampson(P0, P1, P["px0"][good], P["px1"][good], T[:3, :3], T[:3, 3], symmetric=True,
                             max_iter=200)
    o_rot, o_t = _rot_err(R, T[:3, :3]), np.linalg.norm(t - T[:3, 3]) / np.linalg.norm(T[:3, 3])
    got = {}
    for rounds in (relpose._CONFIRM_ROUNDS, 0):
        monkeypatch.setattr(relpose, "_CONFIRM_ROUNDS", rounds)
        res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"], rng=seed // 100, residual_threshold=thr)
        assert res, res.message
        rot, terr = _rot_err(res.R, T[:3, :3]), np.linalg.norm(res.t - T[:3, 3]) / np.linalg.norm(T[:3, 3])
        got[rounds] = (rot <= 2 * o_rot + 0.25 and terr <= 2 * o_t + 0.05, res.left_out)
    (ok, left_out), (ok_without, left_out_without) = got.values()
    assert ok and not ok_without, (o_rot, o_t)
    assert left_out.sum() >= left_out_without.sum() + 8  # the step left out 10 and 12 more here
    assert (left_out & ~good).sum() >= 0.9 * left_out.sum()  # nearly all of them wrong matches


@pytest.mark.parametrize("k0, k1", [("two-slit", "pencil"), ("pinhole", "pushbroom"), ("oblique", "oblique")])
def test_the_confirmation_leaves_no_exact_match_out(k0, k1):
    # exact matches lie on the epipolar variety of every fit of the others: whatever their leverage, the fit
    # without them puts them back (a true match of high leverage agrees with the others)
    P = random_relpose_problem(k0, k1, np.random.default_rng(7), 1000)
    res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"])
    assert res, res.message
    assert not res.left_out.any() and res.inliers.all()


def test_a_bad_fitting_threshold_is_refused_with_the_range():
    P = random_relpose_problem("two-slit", "pencil", np.random.default_rng(0), 30)
    for bad in (0, -1.0, 2.0, True, "1"):
        res = estimate_relative_pose(P["c0"], P["c1"], P["px0"], P["px1"], residual_threshold=1.5, fit_threshold=bad)
        assert not res and "`fit_threshold`" in res.message and "(0, residual_threshold = 1.5]" in res.message

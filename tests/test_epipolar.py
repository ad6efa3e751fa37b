"""Epipolar geometry: F and E for every kind pair, estimation, RANSAC, trilinear constraints, relative pose."""

import numpy as np
import pytest
from conftest import KINDS, make_camera
from scipy.spatial.transform import Rotation

import cameras
from cameras import CameraError
from cameras.epipolar import (
    EssentialModel,
    FundamentalModel,
    algebraic_residuals,
    epipolar_curve,
    essential_matrix,
    fundamental_matrix,
    lift_matrix,
    ransac,
    ray_distances,
    relative_pose,
    sampson_residuals,
    trilinear_residuals,
    trilinear_tensors,
)
from cameras.projection import lift

NONCENTRAL = ("two-slit", "pushbroom", "pencil", "oblique")


def pair(k0, k1, seed=0):
    rng = np.random.default_rng(seed)
    c0 = make_camera(k0, seed + 1, world=False)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.uniform(-0.1, 0.1, 3)).as_matrix()
    T[:3, 3] = rng.uniform(-0.4, 0.4, 3)
    c1 = make_camera(k1, seed + 2, world=False).transformed(T)
    X = rng.uniform([-1, -1, 3], [1, 1, 6], (300, 3))
    return c0, c1, X


@pytest.mark.parametrize("k1", KINDS)
@pytest.mark.parametrize("k0", KINDS)
def test_F_and_E_hold_on_exact_matches(k0, k1):
    c0, c1, X = pair(k0, k1)
    u0, u1 = c0.project(X), c1.project(X)
    F = fundamental_matrix(c0, c1)
    assert algebraic_residuals(F, u0, u1).max() < 1e-12
    assert sampson_residuals(F, u0, u1).max() < 1e-6
    es = essential_matrix(c0, c1)
    assert es.E.shape == (3 if c0.kind == "pinhole" else 4, 3 if c1.kind == "pinhole" else 4)
    a, b = es.lifts(u0, u1)
    r = np.abs(np.einsum("ni,ij,nj->n", a, es.E, b)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    assert r.max() < 1e-12 * np.linalg.norm(es.E)
    assert ray_distances(c0, c1, u0, u1).max() < 1e-9
    # and wrong matches are visible
    assert np.median(sampson_residuals(F, u0, np.roll(u1, 1, axis=0))) > 0.05
    assert np.median(ray_distances(c0, c1, u0, np.roll(u1, 1, axis=0))) > 1e-3


@pytest.mark.parametrize("k1", KINDS)
@pytest.mark.parametrize("k0", KINDS)
def test_essential_from_the_minimal_count_of_exact_matches(k0, k1):
    c0, c1, X = pair(k0, k1, 3)
    es = essential_matrix(c0, c1)
    n = EssentialModel.min_samples_for(c0.kind, c1.kind)
    assert n in (8, 11, 15)
    un0 = np.c_[c0.project(X), np.ones(len(X))] @ es.K0.T
    un1 = np.c_[c1.project(X), np.ones(len(X))] @ es.K1.T
    m = EssentialModel.from_estimate(un0[:n], un1[:n], c0.kind, c1.kind)
    assert m, m
    E = es.E / np.linalg.norm(es.E)
    assert min(np.linalg.norm(m.E - E), np.linalg.norm(m.E + E)) < 1e-8
    assert m.residuals(un0, un1).max() < 1e-9
    fail = EssentialModel.from_estimate(un0[:n - 1], un1[:n - 1], c0.kind, c1.kind)
    assert not fail and "at least" in fail.message


@pytest.mark.parametrize("k0, k1", [(a, b) for a in NONCENTRAL for b in NONCENTRAL])
def test_fundamental_estimate_from_35_matches(k0, k1):
    c0, c1, X = pair(k0, k1, 5)
    u0, u1 = c0.project(X), c1.project(X)
    m = FundamentalModel.from_estimate(u0[:35], u1[:35])
    assert m, m
    assert m.residuals(u0, u1).max() < 1e-5  # pixels, on all 300 (held-out included)
    F = fundamental_matrix(c0, c1)
    F /= np.linalg.norm(F)
    assert min(np.linalg.norm(m.F - F), np.linalg.norm(m.F + F)) < 1e-6


def test_fundamental_estimate_failures_carry_messages():
    c0, c1, X = pair("pinhole", "two-slit")
    m = FundamentalModel.from_estimate(c0.project(X), c1.project(X))
    assert not m and "central" in m.message
    m = FundamentalModel.from_estimate(np.zeros((10, 2)), np.zeros((10, 2)))
    assert not m and "at least 35" in m.message


def test_lift_matrix():
    T = np.array([[2.0, 0.1, -3], [0.2, 1.5, 4], [0.01, 0.02, 1]])
    u = np.random.default_rng(0).standard_normal((20, 3))
    np.testing.assert_allclose(lift(u @ T.T), lift(u) @ lift_matrix(T).T, atol=1e-10)


def test_ransac_with_outliers_and_noise():
    c0, c1, X = pair("two-slit", "oblique", 7)
    rng = np.random.default_rng(0)
    X = rng.uniform([-1, -1, 3], [1, 1, 6], (400, 3))
    u0, u1 = c0.project(X), c1.project(X)
    u1n = u1 + rng.normal(0, 0.2, u1.shape)
    out = rng.random(len(u1)) < 0.3
    u1n[out] = rng.uniform([0, 0], [c1.width, c1.height], (out.sum(), 2))
    model, inliers = ransac(FundamentalModel, (u0, u1n), min_samples=35, residual_threshold=1.5, max_trials=300,
                            rng=1)
    assert model
    # random outliers near an epipolar conic (curves cover much of the image) are indistinguishable
    assert (inliers & out).sum() < 0.25 * out.sum() and (inliers & ~out).sum() > 0.9 * (~out).sum()
    assert np.median(model.residuals(u0, u1)) < 0.5


def test_epipolar_curve_passes_through_the_match():
    c0, c1, X = pair("pencil", "two-slit", 2)
    F = fundamental_matrix(c0, c1)
    u0, u1 = c0.project(X[:5]), c1.project(X[:5])
    for a, b in zip(u0, u1):
        if not c1.in_image(b[None])[0]:
            continue
        lines = epipolar_curve(F, a, c1.width, c1.height, step=0.25)
        d = min(np.min(np.linalg.norm(line - b, axis=1)) for line in lines)
        assert d < 0.5


def test_trilinear_constraints():
    c0, c1, X = pair("two-slit", "pencil", 4)
    c2 = make_camera("oblique", 9, world=False)
    T = np.eye(4)
    T[:3, 3] = [-0.3, 0.2, 0.1]
    c2 = c2.transformed(T)
    u0, u1, u2 = (c.project(X[:50]) for c in (c0, c1, c2))
    assert trilinear_residuals(c0, c1, c2, u0, u1, u2).max() < 1e-9
    assert trilinear_residuals(c0, c1, c2, u0, u1, np.roll(u2, 1, axis=0)).min() > 1e-6
    Tt = trilinear_tensors(c0, c1, c2)
    assert Tt.shape == (16, 6, 6, 6)
    l0, l1, l2 = (lift(np.c_[u, np.ones(len(u))]) for u in (u0, u1, u2))
    vals = np.einsum("jxyz,nx,ny,nz->nj", Tt, l0, l1, l2)
    scale = np.einsum("jxyz,nx,ny,nz->nj", np.abs(Tt), np.abs(l0), np.abs(l1), np.abs(l2))
    assert np.max(np.abs(vals) / scale) < 1e-12
    # the constraints have rank 4 on generic triples (the seed's "four trilinear constraints")
    s = np.linalg.svd(Tt.reshape(16, -1), compute_uv=False)
    assert np.sum(s > 1e-9 * s[0]) >= 4


@pytest.mark.parametrize("k0, k1", [("two-slit", "two-slit"), ("pushbroom", "pencil"), ("oblique", "two-slit"),
                                    ("pinhole", "oblique")])
def test_relative_pose_from_exact_matches(k0, k1):
    rng = np.random.default_rng(11)
    c0 = make_camera(k0, 1, world=False)
    c1_local = make_camera(k1, 2, world=False)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.05, -0.1, 0.03]).as_matrix()
    T[:3, 3] = [0.4, 0.1, 0.05]
    c1 = c1_local.transformed(np.linalg.inv(T))
    X = rng.uniform([-1, -1, 3], [1, 1, 6], (80, 3))
    pose = relative_pose(c0, c1_local, c0.project(X), c1.project(X), starts=12)
    np.testing.assert_allclose(pose.R, T[:3, :3], atol=1e-6)
    np.testing.assert_allclose(pose.t, T[:3, 3], atol=1e-6)


def test_relative_pose_of_two_central_cameras_is_refused():
    c0, c1 = make_camera("pinhole", 1, world=False), make_camera("pinhole", 2, world=False)
    with pytest.raises(CameraError, match="central"):
        relative_pose(c0, c1, np.zeros((10, 2)), np.zeros((10, 2)))


def test_reference_fundamental_matrix_is_reproduced():
    """shared/reference/linear-cameras.json: F of its two-slit and oblique cameras, up to scale."""
    import json
    from pathlib import Path

    ref = json.loads((Path(__file__).parent / "data" / "linear-cameras.json").read_text())
    cams = {r["type"]: cameras.camera_from_dict({k: r[k] for k in ("width", "height", "map", "retina")})
            for r in ref["cameras"]}
    F = fundamental_matrix(cams["two-slit"], cams["oblique"])
    Fr = np.array(ref["fundamental"]["F"])
    a, b = F.ravel() / np.linalg.norm(F), Fr.ravel() / np.linalg.norm(Fr)
    assert min(np.abs(a - b).max(), np.abs(a + b).max()) < 1e-9


def test_fundamental_refinement_reduces_the_geometric_error():
    c0, c1, X = pair("two-slit", "pencil", 8)
    rng = np.random.default_rng(1)
    X = rng.uniform([-1, -1, 3], [1, 1, 6], (400, 3))
    u0, u1 = c0.project(X), c1.project(X)
    noisy = u1 + rng.normal(0, 0.5, u1.shape)
    lin = FundamentalModel.from_estimate(u0[:200], noisy[:200])
    ref = lin.refine(u0[:200], noisy[:200])
    assert np.mean(ref.residuals(u0[:200], noisy[:200]) ** 2) <= np.mean(lin.residuals(u0[:200], noisy[:200]) ** 2)
    # and on held-out exact matches the refined F is at least as good
    assert np.median(ref.residuals(u0[200:], u1[200:])) <= 1.05 * np.median(lin.residuals(u0[200:], u1[200:]))

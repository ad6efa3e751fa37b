"""LinearCamera: direct/inverse projection, congruence membership, normalized coordinates, Table 3."""

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import KINDS, make_camera, scene_points
from hypothesis import given, settings
from hypothesis import strategies as st

import cameras
from cameras import standard as S
from cameras.lines import join, point_on_line, reciprocal_product
from cameras.projection import direct_projection, inverse_projection, inverse_projection_matrix, lift

REF = Path(__file__).parent / "data" / "linear-cameras.json"  # copy of shared/reference/linear-cameras.json


def unit_rows(a):
    a = np.asarray(a, dtype=float)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def assert_parallel(a, b, atol=1e-9):
    """Rows of a and b equal up to a (signed) scale each."""
    a, b = unit_rows(a), unit_rows(b)
    err = np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1))
    assert err.max() <= atol, err.max()


def test_reference_values():
    """Independent float64 values (shared/reference/linear-cameras.json, computed outside this code)."""
    ref = json.loads(REF.read_text())
    for r in ref["cameras"]:
        cam = cameras.camera_from_dict({k: r[k] for k in ("type", "width", "height", "map", "retina")})
        assert cam.kind == r["type"]
        np.testing.assert_allclose(cam.project(r["points"]), r["pixels"], atol=1e-9)
        o, d = cam.rays(r["pixels"])
        np.testing.assert_allclose(o, r["ray_origins"], atol=1e-9)
        np.testing.assert_allclose(d, r["ray_directions"], atol=1e-9)
    # the fundamental matrix of the file's two-slit and oblique cameras (6x6, pixel coordinates):
    # corresponding pixels of a common scene point satisfy lift(u0) F lift(u1) = 0
    cams = {r["type"]: cameras.camera_from_dict({k: r[k] for k in ("width", "height", "map", "retina")})
            for r in ref["cameras"]}
    F = np.array(ref["fundamental"]["F"])
    c0, c1 = cams["two-slit"], cams["oblique"]
    X = np.array(ref["cameras"][1]["points"])
    u0 = np.c_[c0.project(X), np.ones(len(X))]
    u1 = np.c_[c1.project(X), np.ones(len(X))]
    res = np.einsum("ni,ij,nj->n", lift(u0), F, lift(u1))
    scale = np.linalg.norm(lift(u0), axis=1) * np.linalg.norm(F) * np.linalg.norm(lift(u1), axis=1)
    assert np.max(np.abs(res) / scale) < 1e-12
    # and F = P~0^T Omega P~1 from our inverse projection matrices, up to scale
    Om = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    F_ours = c0.inverse_projection_matrix().T @ Om @ c1.inverse_projection_matrix()
    assert_parallel(F_ours.ravel()[None], F.ravel()[None], atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(KINDS), st.integers(0, 100_000))
def test_project_of_rays_round_trip(kind, seed):
    cam = make_camera(kind, seed)
    px, X = scene_points(cam, 500, seed)
    err = np.abs(cam.project(X) - px).max(axis=1)
    # 1e-9 px, except where the camera magnifies float64 rounding of X itself beyond that: the local
    # magnification |d px / d X| reaches ~2e6 px per unit near a pencil camera's focal region
    # (found by hypothesis: pencil, seed 0), so the bound grows with it
    h = 1e-6
    J = np.stack([(cam.project(X + h * e) - cam.project(X - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    tol = 1e-9 + 10 * np.finfo(float).eps * np.linalg.norm(X, axis=1) * np.linalg.norm(J, axis=(1, 2))
    assert np.all(err <= tol), (err.max(), tol[np.argmax(err / tol)])
    assert np.all(cam.visible(X))
    # homogeneous input and 2D batch shapes
    Xh = np.c_[X, np.ones(len(X))] * 3.0
    np.testing.assert_allclose(cam.project(Xh.reshape(10, 50, 4)).reshape(-1, 2), px, atol=1e-9)


def test_project_equals_seed_equation(kind):
    """Fast path vs the plain Eq. 1-2 with the pseudo-inverse of Y (for the pinhole, the centre form)."""
    cam = make_camera(kind, 5)
    _, X = scene_points(cam, 200)
    Xh = cameras.homogeneous(X)
    u = direct_projection(cam.effective_map, cam.retina_plane, cam.retina_basis, Xh)
    np.testing.assert_allclose(u[:, :2] / u[:, 2:], cam.project(X), atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_rays_lie_in_the_congruence(kind, seed):
    cam = make_camera(kind, seed)
    px = np.random.default_rng(seed).uniform([0, 0], [cam.width, cam.height], (300, 2))
    o, d = cam.rays(px)
    xi = join(np.c_[o, np.ones(len(o))], np.c_[o + d, np.ones(len(o))])
    assert np.all(d @ cam.normal > 0)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, atol=1e-12)
    if cam.kind == "pinhole":
        assert np.all(point_on_line(cam.centre, xi))
    elif cam.kind == "two-slit":
        for s in cam.slits:
            assert np.max(np.abs(reciprocal_product(xi, s))) < 1e-9
    elif cam.kind == "pencil":
        assert np.max(np.abs(reciprocal_product(xi, cam.axis))) < 1e-9
        # in the right plane: N x is the ray's point on the axis, for any point x of the ray
        a = cam.classification.eigenvalues[0].real
        N = cam.map - a * np.eye(4)
        x = np.c_[o + 2.0 * d, np.ones(len(o))]
        Nx = x @ N.T
        assert np.all(point_on_line(Nx, xi, 1e-8))
        assert np.all(point_on_line(Nx, cam.axis, 1e-8))
    cong = cameras.LinearCongruence.from_map(cam.map)
    assert np.all(cong.contains(xi, 1e-8))
    if cam.kind == "oblique":  # no two rays meet
        r = reciprocal_product(xi[:100, None], xi[None, :100])
        off = ~np.eye(100, dtype=bool)
        assert np.min(np.abs(r[off])) > 1e-9


def test_plucker_equals_join_and_inverse_projection_matrix(kind):
    cam = make_camera(kind, 2)
    px = np.random.default_rng(0).uniform([0, 0], [cam.width, cam.height], (200, 2))
    o, d = cam.rays(px)
    xi = cam.plucker(px)
    assert_parallel(xi, join(np.c_[o, np.ones(len(o))], np.c_[o + d, np.ones(len(o))]))
    Pt = cam.inverse_projection_matrix()
    u = np.c_[px, np.ones(len(px))]
    np.testing.assert_allclose(lift(u) @ Pt.T, xi, atol=1e-9 * np.abs(xi).max())


def test_normalized_coordinates_and_standard_formulas(kind):
    """Prop. 6: K u ~ pi_d^s(M^-1 X) and the line of u is [xi_0..xi_k] mu^s(K u)."""
    cam = make_camera(kind, 4)
    px, X = scene_points(cam, 300)
    M, K = cam.normalized()
    un = np.c_[px, np.ones(len(px))] @ K.T
    Xs = cameras.homogeneous(X) @ np.linalg.inv(M).T
    assert_parallel(un, S.standard_project(cam.kind, Xs), atol=1e-8)
    lines = (S.standard_lines(cam.kind, M) @ S.standard_lift(cam.kind, un).T).T
    assert_parallel(lines, cam.plucker(px), atol=1e-8)


def test_pinhole_normalized_coordinates_are_ray_directions():
    cam = make_camera("pinhole", 8)
    px, X = scene_points(cam, 50)
    M, K = cam.normalized()
    un = np.c_[px, np.ones(len(px))] @ K.T
    dirs = (X - cam.centre[:3]) @ M[:3, :3]  # M's first columns are an orthonormal frame
    assert_parallel(un, dirs)


@pytest.mark.parametrize("kind", S.STANDARD_KINDS)
def test_table3_reproduced_by_the_general_formulas(kind):
    """The general Eq. 1-5 on the standard cameras give exactly Table 3's pi_d^s, lines and mu^s."""
    A, R, Y = S.standard_map(kind), S.standard_retina(kind), S.standard_retina_basis(kind)
    assert np.allclose(R @ Y, 0)
    rng = np.random.default_rng(0)
    X = rng.standard_normal((100, 4))
    if kind == "pinhole":
        # the standard pinhole's retina is its eigen-plane: use the lines y v e3 (docs/camera-model.md, section 5)
        C = np.array([0, 0, 0, 1.0])
        y = (R @ C) * X - (X @ R)[:, None] * C
        u = y @ np.linalg.pinv(Y).T
    else:
        u = direct_projection(A, R, Y, X)
    assert_parallel(u, S.standard_project(kind, X), atol=1e-12)
    uu = rng.standard_normal((100, 3))
    if kind == "pinhole":
        xi = join(uu @ Y.T, np.array([0, 0, 0, 1.0]))
    else:
        xi = inverse_projection(A, Y, uu)
    assert_parallel(xi, (S.standard_lines(kind) @ S.standard_lift(kind, uu).T).T, atol=1e-12)
    if kind != "pinhole":
        # and P~ mu(u) is the same line (Eq. 5)
        assert_parallel(lift(uu) @ inverse_projection_matrix(A, Y).T, xi, atol=1e-12)


def test_pinhole_eigen_plane_caveat():
    """A pinhole given by a general admissible map whose eigen-plane cuts the scene still projects right."""
    C = np.array([0.2, -0.1, -2.0, 1.0])
    w = np.array([0.0, 0.0, 1.0, -3.0])  # eigen-plane z = 3, in the middle of the scene
    A = np.outer(C, w) + 0.7 * np.eye(4)
    o, ex, ey = cameras.look_at_retina([0, 0, 0], [0, 0, 1], [0, 1, 0], 2.0, 64, 48)
    cam = cameras.LinearCamera(A, o, ex, ey, 64, 48)
    assert cam.kind == "pinhole"
    px = np.random.default_rng(0).uniform([0, 0], [64, 48], (100, 2))
    ro, rd = cam.rays(px)
    t = (3.0 - ro[:, 2]) / rd[:, 2]  # points exactly on the eigen-plane
    X = ro + t[:, None] * rd
    np.testing.assert_allclose(cam.project(X), px, atol=1e-9)
    # the plain seed formula degenerates there (x v Ax = 0), which is what the caveat is about
    u = direct_projection(A, cam.retina_plane, cam.retina_basis, cameras.homogeneous(X))
    assert np.max(np.abs(u)) < 1e-9


def test_ambiguity_locus_projects_to_nan():
    cam = make_camera("two-slit", None)
    s = cam.slits[0]
    p = np.cross(s[:3], s[3:]) / np.dot(s[:3], s[:3])
    assert np.all(np.isnan(cam.project(p[None])))


def test_visibility_side():
    cam = make_camera("pinhole", None)
    o = cam.retina_origin + cam.ex * 32 + cam.ey * 24
    assert cam.visible([o + cam.normal])[0] and not cam.visible([o - cam.normal])[0]
    assert not cam.visible([o])[0]


def test_types_and_properties(kind):
    cam = make_camera(kind, 1)
    assert cam.type == kind
    assert cam.kind == {"orthographic": "pinhole", "pushbroom": "two-slit"}.get(kind, kind)
    info = cam.intrinsics()
    assert info["type"] == kind


def test_intrinsics_pinhole_from_fov():
    cam = cameras.pinhole([0, 0, 0], target=[0, 0, 1], fov=90, width=64, height=48)
    info = cam.intrinsics()
    np.testing.assert_allclose(info["principal_point"], [32, 24], atol=1e-9)
    np.testing.assert_allclose(info["focal_length"], (32, 32), atol=1e-9)  # tan(45 deg) * 32 px


def test_intrinsics_two_slit_points_are_slit_traces():
    cam = make_camera("two-slit", 6)
    for u, s in zip(cam.intrinsics()["slit_points"], cam.slits):
        y = cam.retina_basis @ u
        assert point_on_line(y, s, 1e-8)


def test_transformed_and_with_size(kind):
    cam = make_camera(kind, 3, world=False)
    px, X = scene_points(cam, 50)
    from conftest import random_rigid
    T = random_rigid(np.random.default_rng(4))
    moved = cam.transformed(T)
    Xm = X @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(moved.project(Xm), px, atol=1e-9)
    half = cam.with_size(32, 24)
    np.testing.assert_allclose(half.project(X), px / 2, atol=1e-9)

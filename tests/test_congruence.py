"""Linear congruences (Table 1, Prop. 5) and General Linear Cameras."""

import numpy as np
import pytest
from conftest import make_camera

import cameras
from cameras import LinearCongruence, classify
from cameras.lines import join, line_from_point_direction, reciprocal_product


def lines_of(cam, n=4, seed=0):
    px = np.random.default_rng(seed).uniform([0, 0], [cam.width, cam.height], (n, 2))
    return cam.plucker(px)


@pytest.mark.parametrize("kind, expect", [("pinhole", "pinhole"), ("orthographic", "pinhole"),
                                          ("two-slit", "two-slit"), ("pushbroom", "two-slit"),
                                          ("pencil", "pencil"), ("oblique", "oblique")])
def test_type_from_four_camera_lines(kind, expect):
    cam = make_camera(kind, 2)
    cong = LinearCongruence.from_lines(lines_of(cam))
    assert cong.kind == expect
    if expect == "two-slit":
        # the two real points of H° ∩ G are the slits
        for s in cong.special_lines:
            assert min(np.linalg.norm(s - t) for t in cam.slits for t in (t, -t)) < 1e-7
    if expect == "pencil":
        a = cong.special_lines[0]
        assert min(np.linalg.norm(a - cam.axis), np.linalg.norm(a + cam.axis)) < 1e-6


@pytest.mark.parametrize("kind", ["two-slit", "pushbroom", "pencil", "oblique", "pinhole"])
def test_congruence_to_map_and_back(kind):
    cam = make_camera(kind, 7)
    cong = LinearCongruence.from_lines(lines_of(cam))
    A = cong.to_map()
    assert classify(A).kind == cam.kind
    # the new map induces the same lines: every camera line is x v Ax for x on it
    px = np.random.default_rng(1).uniform([0, 0], [cam.width, cam.height], (50, 2))
    y = cameras.homogeneous(cam.retina_points(px))
    xi = join(y, y @ A.T)
    ref = cam.plucker(px)
    cosines = np.abs(np.sum(xi * ref, axis=1)) / np.linalg.norm(xi, axis=1) / np.linalg.norm(ref, axis=1)
    np.testing.assert_allclose(cosines, 1, atol=1e-9)
    # and from_lines builds the same camera
    cam2 = cameras.from_lines(lines_of(cam), retina=(cam.retina_origin, cam.ex, cam.ey), width=cam.width,
                              height=cam.height)
    pts = cam.retina_points(px) + 3 * cam.rays(px)[1]
    np.testing.assert_allclose(cam2.project(pts), px, atol=1e-8)


def test_three_concurrent_lines_are_a_bundle():
    C = np.array([1.0, 2, 3])
    L = np.stack([line_from_point_direction(C, d) for d in ([1, 0, 0], [0, 1, 0], [1, 1, 1.0])])
    cong = LinearCongruence.from_lines(L)
    assert cong.kind == "pinhole"
    np.testing.assert_allclose(cong.centre[:3] / cong.centre[3], C)


def test_three_skew_lines_are_not_a_camera():
    L = np.stack([line_from_point_direction([0, 0, z], d) for z, d in ((0, [1, 0, 0]), (1, [0, 1, 0]),
                                                                       (2, [1, 1, 0.0]))])
    with pytest.raises(cameras.CameraError, match="regulus"):
        LinearCongruence.from_lines(L)


def test_screw_is_rejected():
    with pytest.raises(cameras.CameraError, match=r"lines\[1\].*screw"):
        LinearCongruence.from_lines(np.array([[1.0, 0, 0, 0, 1, 0], [1, 0, 0, 1, 0, 0], [0, 1, 0, 0, 0, 1],
                                              [0, 0, 1, 1, 0, 0]]))


def test_dependent_lines_rejected():
    xi = line_from_point_direction([0, 0, 0], [1, 0, 0])
    with pytest.raises(cameras.CameraError, match="dimension"):
        LinearCongruence.from_lines(np.stack([xi, 2 * xi, xi, -xi]))


def test_degenerate_congruence():
    """H° inside G: H° a flat pencil (point p, plane z = 0), H = lines through p or in the plane."""
    p = np.array([0.0, 0, 0])
    L = np.stack([line_from_point_direction(p, d) for d in ([1, 0, 1.0], [0, 1, 1.0], [1, -1, 3.0])]
                 + [line_from_point_direction([0, 1, 0], [1, 0, 0.0])])
    cong = LinearCongruence.from_lines(L)
    assert cong.kind == "degenerate"
    with pytest.raises(cameras.NotAdmissibleError, match="degenerate"):
        cong.to_map()


def test_degenerate_map_lines_are_a_bundle_centred_on_its_eigen_plane():
    A = np.diag([2.0, 2, 2, 2])
    A[3, 2] = 1.0  # diag(a, a, U): eigen-plane x2 = 0, lines x v e3
    assert classify(A).kind == "degenerate"
    X = np.random.default_rng(0).standard_normal((4, 4))
    cong = LinearCongruence.from_lines(join(X, X @ A.T))
    assert cong.kind == "pinhole"
    np.testing.assert_allclose(np.abs(cong.centre), [0, 0, 0, 1], atol=1e-9)
    with pytest.raises(cameras.NotAdmissibleError, match="degenerate"):
        cameras.LinearCamera(A, [0, 0, 1], [0.1, 0, 0], [0, 0.1, 0], 8, 8)


# Yu-McMillan General Linear Cameras: generator rays (s, t, u, v) through (s, t, 0) and (u, v, 1)
GLC = {
    "pinhole": [[0, 0, 0.5, 0.5], [1, 0, 1, 0.5], [0, 1, 0.5, 1]],  # all through (-1, -1, -1)
    "orthographic": [[0, 0, 0.2, 0.1], [1, 0, 1.2, 0.1], [0, 1, 0.2, 1.1]],
    "two-slit": [[0, 0, 0, 0], [1, 0, 2, 0], [0, 1, 0, 3]],
    "pencil": [[0, 0, 0, 0], [1, 0, 1, 0], [0, 1, 1, 1]],
    "oblique": [[0, 0, 0, 0], [1, 0, 1, 1], [0, 1, -1, 1]],
}


@pytest.mark.parametrize("name", list(GLC))
def test_glc_types(name):
    cong = cameras.glc_congruence(GLC[name])
    expect = "pinhole" if name == "orthographic" else name
    assert cong.kind == expect
    if name != "pinhole" and name != "orthographic":
        W = np.random.default_rng(0).dirichlet([1, 1, 1], 20)
        assert np.all(cong.contains(cameras.glc_rays(GLC[name], W), 1e-8))


def test_glc_pencil_generators_meet_the_axis():
    cong = cameras.glc_congruence(GLC["pencil"])
    W = np.random.default_rng(3).dirichlet([1, 1, 1], 10)
    r = reciprocal_product(cameras.glc_rays(GLC["pencil"], W), cong.special_lines[0])
    assert np.max(np.abs(r)) < 1e-9


def test_from_glc_camera_sees_its_generators():
    o, ex, ey = cameras.look_at_retina([0.3, 0.3, 0.25], [0.3, 0.3, 1], [0, 1, 0], 2.0, 32, 32)
    cam = cameras.from_glc(GLC["two-slit"], retina=(o, ex, ey), width=32, height=32)
    assert cam.kind == "two-slit"
    # a point on a generator ray projects onto the retina where that generator crosses it
    s, t, u, v = GLC["two-slit"][1]
    a, b = np.array([s, t, 0.0]), np.array([u, v, 1.0])
    X = a + 3.0 * (b - a)
    px = cam.project(X[None])[0]
    ro, rd = cam.rays(px[None])
    xi = join(np.append(ro[0], 1), np.append(ro[0] + rd[0], 1))
    assert abs(reciprocal_product(xi, join(np.append(a, 1), np.append(b, 1)))) < 1e-9

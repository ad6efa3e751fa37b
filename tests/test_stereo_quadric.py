"""Resampled rectification of quadric-family stereo pairs (cameras.epipolar.quadric)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_camera, random_rigid

import cameras
from cameras.epipolar import stereo_compatible
from cameras.epipolar.quadric import QuadricRectification, rectify_quadrics

W, H = 64, 48
S = np.array([[0.0, -1.0], [1.0, 0.0]])


def clifford_pair(world: np.ndarray, *, r0: float = 2.0, k: float = 8.0, b: float = 0.8, extent: float = 1.0
                  ) -> tuple[cameras.LinearCamera, cameras.LinearCamera, np.ndarray]:
    """Oblique cameras of the left and right Clifford parallels about the local z axis (maps ``diag(S, S)`` and
    ``diag(S, -S)``), retinas ``r0`` from the axis facing +z, view 1's moved by ``-b`` across, the local z
    stretched by ``k`` (rays tilted by ``atan(r0 / k)``), then moved by ``world``. Also returns
    ``world_from_local``."""
    J0, J1 = np.zeros((4, 4)), np.zeros((4, 4))
    J0[:2, :2], J0[2:, 2:] = S, S
    J1[:2, :2], J1[2:, 2:] = S, -S
    ret0 = cameras.look_at_retina([r0, 0, 0], [r0, 0, 1], [0, 1, 0], extent, W, H)
    ret1 = cameras.look_at_retina([r0, -b, 0], [r0, -b, 1], [0, 1, 0], extent, W, H)
    M = world @ np.diag([1.0, 1.0, k, 1.0])
    c0 = cameras.from_map(J0, retina=ret0, width=W, height=H).transformed(M)
    c1 = cameras.from_map(J1, retina=ret1, width=W, height=H).transformed(M)
    return c0, c1, M


def skew_quadrilateral_pair() -> tuple[cameras.LinearCamera, cameras.LinearCamera]:
    """Two two-slit cameras whose four slits form a skew quadrilateral (each slit of one meets both of the other)."""
    s1, s2 = (np.array([0, 0, -1.0]), np.array([0, 1.0, 0])), (np.array([0, 0, -2.5]), np.array([1.0, 0, 0]))
    P1, P2, P3, P4 = (np.array(v) for v in ([0, 0.3, -1.0], [0.5, 0, -2.5], [0, -0.4, -1.0], [-0.6, 0, -2.5]))
    ret = cameras.look_at_retina([0, 0, 0], [0, 0, 1], [0, 1, 0], 2.0, W, H)
    c0 = cameras.two_slit(s1, s2, retina=ret, width=W, height=H)
    c1 = cameras.two_slit((P1, P2 - P1), (P3, P4 - P3), retina=ret, width=W, height=H)
    return c0, c1


def _points(cam: cameras.LinearCamera, n: int, lo: float, hi: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    o, d = cam.rays(rng.uniform([0, 0], [cam.width, cam.height], (n, 2)))
    return o + rng.uniform(lo, hi, (n, 1)) * d


PAIRS = {
    "clifford": lambda: clifford_pair(random_rigid(np.random.default_rng(5)))[:2],
    "clifford-wide": lambda: clifford_pair(random_rigid(np.random.default_rng(6)), r0=5.0, k=30.0, b=1.5,
                                           extent=2.5)[:2],
}
DEPTHS = {"clifford": 6.0, "clifford-wide": 12.0}


@pytest.fixture(params=sorted(PAIRS))
def pair(request) -> tuple[str, cameras.LinearCamera, cameras.LinearCamera]:
    c0, c1 = PAIRS[request.param]()
    return request.param, c0, c1


def test_the_pairs_are_quadric_families(pair) -> None:
    _, c0, c1 = pair
    r = stereo_compatible(c0, c1)
    assert r and r.family == "quadrics"


def test_corresponding_points_share_their_row(pair) -> None:
    name, c0, c1 = pair
    rect = rectify_quadrics(c0, c1, depth=DEPTHS[name])
    assert isinstance(rect, QuadricRectification) and (rect.width, rect.height) == (W, H)
    X = _points(c0, 400, 1.0, 5.0, 3)
    a, b = rect.rectified_coordinates(0, X), rect.rectified_coordinates(1, X)
    ok = np.isfinite(a).all(1) & np.isfinite(b).all(1)
    assert ok.mean() > 0.9
    # the bar is 1e-4 px; float64 gives about 1e-13
    assert np.max(np.abs(a[ok, 1] - b[ok, 1])) <= 1e-9


def test_pixels_round_trip_and_triangulate(pair) -> None:
    name, c0, c1 = pair
    rect = rectify_quadrics(c0, c1, depth=DEPTHS[name])
    rng = np.random.default_rng(7)
    px = rng.uniform([0, 0], [W, H], (200, 2))
    P = rect.plane_points(px)
    fin = np.isfinite(P).all(1)  # a row's quadric may miss a column's line at the image's corners
    assert fin.mean() > 0.99
    px, P = px[fin], P[fin]
    assert np.allclose(np.abs((P - rect.centre) @ rect.normal), 0, atol=1e-9)  # on the plane
    for view in (0, 1):  # a point of the plane has disparity 0: the same rectified pixel in both views
        back = rect.rectified_coordinates(view, P)
        assert np.max(np.abs(back - px)) <= 1e-8
    # a scene point from its view-0 pixel and disparity: the two rays meet at it
    X = _points(c0, 300, 1.0, 5.0, 11)
    a, b = rect.rectified_coordinates(0, X), rect.rectified_coordinates(1, X)
    ok = np.isfinite(a).all(1) & np.isfinite(b).all(1)
    Xt = rect.triangulate(a[ok], a[ok, 0] - b[ok, 0])
    rel = np.linalg.norm(Xt - X[ok], axis=1) / np.linalg.norm(X[ok] - rect.origin, axis=1)
    assert np.max(rel) <= 1e-8, np.max(rel)


def test_points_before_the_plane_have_positive_disparity() -> None:
    c0, c1, _ = clifford_pair(np.eye(4))
    rect = rectify_quadrics(c0, c1, depth=12.0)
    X = _points(c0, 300, 2.0, 9.0, 2)
    a, b = rect.rectified_coordinates(0, X), rect.rectified_coordinates(1, X)
    ok = np.isfinite(a).all(1) & np.isfinite(b).all(1)
    assert ok.mean() > 0.9 and np.all(a[ok, 0] - b[ok, 0] > 0)


def test_rows_are_the_clifford_quadrics() -> None:
    """Independent check: in local coordinates the epipolar surfaces are ``x^2 + y^2 = t (z^2 + w^2)``; rows must
    be a monotone function of ``t`` (one row per surface, ordered), whatever the world placement."""
    world = random_rigid(np.random.default_rng(9))
    c0, c1, M = clifford_pair(world)
    rect = rectify_quadrics(c0, c1, depth=6.0)
    X = _points(c0, 300, 1.0, 5.0, 4)
    y = rect.rectified_coordinates(0, X)[:, 1]
    L = np.append(X, np.ones((len(X), 1)), axis=1) @ np.linalg.inv(M).T
    t = (L[:, 0] ** 2 + L[:, 1] ** 2) / (L[:, 2] ** 2 + L[:, 3] ** 2)
    ok = np.isfinite(y)
    order = np.argsort(t[ok])
    dy = np.diff(y[ok][order])
    assert np.all(dy >= -1e-9) or np.all(dy <= 1e-9)


def test_a_skew_quadrilateral_seen_head_on_folds_and_is_refused() -> None:
    c0, c1 = skew_quadrilateral_pair()
    assert stereo_compatible(c0, c1).family == "quadrics"
    with pytest.raises(cameras.CameraError, match="the columns fold: on [0-9]+ of 289 sampled points"):
        rectify_quadrics(c0, c1, depth=6.0)


def test_a_planes_pair_is_sent_to_rectify() -> None:
    c0 = cameras.look_at("two-slit", [0, 0, 4], [0, 0, 0], width=W, height=H)
    T = np.eye(4)
    T[0, 3] = 0.3
    with pytest.raises(cameras.CameraError, match="epipolar surfaces are planes: rectify it with"):
        rectify_quadrics(c0, c0.transformed(T), depth=4.0)


def test_a_pair_of_no_family_is_refused_with_the_reason() -> None:
    with pytest.raises(cameras.CameraError, match="not a quadric-family pair .*no doubly ruled quadric family"):
        rectify_quadrics(make_camera("two-slit", 1), make_camera("two-slit", 2), depth=4.0)


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), "3", True])
def test_bad_depth_names_the_argument(bad) -> None:
    c0, c1, _ = clifford_pair(np.eye(4))
    with pytest.raises(cameras.CameraError, match="`depth`: expected a positive distance"):
        rectify_quadrics(c0, c1, depth=bad)


def test_bad_arguments_name_themselves() -> None:
    c0, c1, _ = clifford_pair(np.eye(4))
    with pytest.raises(TypeError, match="`cam1`: expected a cameras.LinearCamera"):
        rectify_quadrics(c0, "cam.json", depth=3.0)
    with pytest.raises(cameras.CameraError, match="`width`: expected a positive number of pixels"):
        rectify_quadrics(c0, c1, depth=3.0, width=0)
    rect = rectify_quadrics(c0, c1, depth=6.0)
    with pytest.raises(cameras.CameraError, match="`view`: expected 0 or 1"):
        rect.rays(2, [[1.0, 1.0]])


@pytest.mark.parametrize("seed", range(8))
def test_random_clifford_pairs_rectify_exactly(seed: int) -> None:
    """Over the family: axis distance, stretch, offset, retina size, plane depth and placement drawn at random."""
    rng = np.random.default_rng(100 + seed)
    r0 = rng.uniform(1.5, 6)
    c0, c1, _ = clifford_pair(random_rigid(rng), r0=r0, k=rng.uniform(3, 60), b=rng.uniform(0.1, 1.5),
                              extent=rng.uniform(0.3, 1.2) * r0 / 1.5)
    depth = rng.uniform(2, 15)
    rect = rectify_quadrics(c0, c1, depth=depth)
    X = _points(c0, 300, 0.5, depth, seed)
    a, b = rect.rectified_coordinates(0, X), rect.rectified_coordinates(1, X)
    ok = np.isfinite(a).all(1) & np.isfinite(b).all(1)
    assert ok.mean() > 0.9 and np.max(np.abs(a[ok, 1] - b[ok, 1])) <= 1e-9
    px = np.stack(np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5), -1).reshape(-1, 2)
    P = rect.plane_points(px)
    fin = np.isfinite(P).all(1)
    assert fin.mean() > 0.99
    assert np.max(np.abs(rect.rectified_coordinates(0, P[fin]) - px[fin])) <= 1e-7


@pytest.mark.parametrize("depth", [1e-3, 1e5])
def test_a_depth_far_from_the_scene_names_depth_not_the_pair(depth: float) -> None:
    c0, c1, _ = clifford_pair(np.eye(4))
    assert stereo_compatible(c0, c1).family == "quadrics"
    with pytest.raises(cameras.CameraError, match="`depth`: .*choose a depth within the scene"):
        rectify_quadrics(c0, c1, depth=depth)

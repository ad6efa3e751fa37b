"""Stereo-compatible pairs of linear cameras (cameras.epipolar.stereo): which pairs, their rectification, the
row invariant and the disparity-to-depth formula, checked against the cameras' own projection and rays."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_camera, random_rigid, scene_points

import cameras
from cameras.epipolar import RectifiedPair, StereoCompatibility, rectify, stereo_compatible, stereo_partner

W, H = 64, 48


def _retina(z: float = 0.0, dx: float = 0.0, turn: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A retina 2 units wide at height z, looking along +z (turned by ``turn`` radians about y)."""
    target = np.array([dx + np.sin(turn), 0.0, z + np.cos(turn)])
    return cameras.look_at_retina([dx, 0.0, z], target, [0, 1, 0], 2.0, W, H)


def _moved(cam: cameras.LinearCamera, T: np.ndarray) -> cameras.LinearCamera:
    return cam.transformed(T)


def _translation(v: list[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = v
    return T


def _pair(family: str) -> tuple[cameras.LinearCamera, cameras.LinearCamera]:
    """One pair per pencil-of-planes family, in general position (a seeded rigid motion of the whole set-up)."""
    rng = np.random.default_rng(7919 + FAMILIES.index(family))
    if family == "two-slit/two-slit":
        # crossed slits; view 1 moved along the horizontal slit, its retina turned by 2 degrees
        s1, s2 = ([0, 0, -1.0], [0, 1.0, 0]), ([0, 0, -2.5], [1.0, 0, 0])
        c0 = cameras.two_slit(s1, s2, retina=_retina(), width=W, height=H)
        c1 = cameras.two_slit(([0.35, 0, -1.0], [0, 1.0, 0]), s2, retina=_retina(dx=0.35, turn=0.035),
                              width=W, height=H)
    elif family == "pinhole/two-slit":
        c0 = cameras.pinhole([0, 0, -1.0], retina=_retina(), width=W, height=H)
        c1 = cameras.two_slit(([0.4, 0, -1.0], [1.0, 0, 0]), ([0.4, 0, -2.5], [0, 1.0, 0]),
                              retina=_retina(dx=0.4), width=W, height=H)
    elif family == "pushbroom/pushbroom (one path)":
        # along-track stereo: one path, fore- and aft-looking ray planes
        s = ([0, 0, -1.0], [1.0, 0, 0])
        c0 = cameras.pushbroom(s, plane_normal=[1, 0, 0.25], retina=_retina(), width=W, height=H)
        c1 = cameras.pushbroom(s, plane_normal=[1, 0, -0.25], retina=_retina(dx=0.3), width=W, height=H)
    elif family == "pushbroom/pushbroom (parallel paths)":
        # across-track stereo: the same ray planes, two parallel paths (the shared slit is at infinity)
        c0 = cameras.pushbroom(([0, 0, -1.0], [1.0, 0, 0]), retina=_retina(), width=W, height=H)
        c1 = cameras.pushbroom(([0, 0.3, -1.0], [1.0, 0, 0]), retina=_retina(), width=W, height=H)
    elif family == "pinhole/pinhole":
        # not rectified: view 1 to the right (ex points to -x here), turned by 3 degrees
        c0 = cameras.pinhole([0, 0, -1.0], retina=_retina(), width=W, height=H)
        c1 = cameras.pinhole([-0.3, 0.02, -1.0], retina=_retina(dx=-0.3, turn=0.05), width=W, height=H)
    elif family == "two-slit/pencil":
        c0 = cameras.two_slit(([0, 0, -1.0], [1.0, 0, 0]), ([0, 0, -2.5], [0, 1.0, 0]), retina=_retina(),
                              width=W, height=H)
        c1 = cameras.pencil(([0, 0, -1.0], [1.0, 0, 0]), plane_direction=[0, 0, 1.0], twist=0.3,
                            retina=_retina(dx=0.2), width=W, height=H)
    elif family == "pencil/pencil":
        c0 = cameras.pencil(([0, 0, -1.0], [1.0, 0, 0]), plane_direction=[0, 0.2, 1.0], twist=0.3,
                            retina=_retina(), width=W, height=H)
        c1 = cameras.pencil(([0, 0, -1.0], [1.0, 0, 0]), plane_direction=[0, -0.2, 1.0], twist=0.3,
                            retina=_retina(), width=W, height=H)
    elif family == "orthographic/orthographic":
        c0 = cameras.orthographic([0.1, 0, 1.0], retina=_retina(), width=W, height=H)
        c1 = cameras.orthographic([-0.1, 0, 1.0], retina=_retina(), width=W, height=H)
    else:
        raise ValueError(family)
    T = random_rigid(rng)
    return _moved(c0, T), _moved(c1, T)


FAMILIES = ("two-slit/two-slit", "pinhole/two-slit", "pushbroom/pushbroom (one path)",
            "pushbroom/pushbroom (parallel paths)", "pinhole/pinhole", "two-slit/pencil", "pencil/pencil",
            "orthographic/orthographic")


def _common_points(rp: RectifiedPair, n: int = 3000, seed: int = 3) -> np.ndarray:
    """Scene points on rays of rectified view 0 at distances 1..8 that rectified view 1 also sees."""
    _, X = scene_points(rp.cam0, n, seed)
    u1 = rp.cam1.project(X)
    ok = rp.cam1.in_image(u1) & rp.cam1.visible(X) & rp.cam0.visible(X)
    return X[ok]


@pytest.mark.parametrize("family", FAMILIES)
def test_each_pencil_of_planes_family_is_found_with_its_line(family: str) -> None:
    c0, c1 = _pair(family)
    r = stereo_compatible(c0, c1)
    assert isinstance(r, StereoCompatibility)
    assert r, r.reason
    assert r.family == "planes" and r.rectifiable and r.decided
    assert r.residual <= 10 * r.tolerance
    # the line is a line, and the cameras' own rays meet it (checked again here on other pixels)
    xi = r.line
    assert abs(xi[:3] @ xi[3:]) <= 1e-12
    for cam in (c0, c1):
        px = np.random.default_rng(5).uniform([0, 0], [W, H], (50, 2))
        rays = cam.plucker(px)
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        # incidence, made scale-free by the set-up size (Plücker moments carry a length)
        inc = np.abs(cameras.reciprocal_product(rays, xi)) / max(1.0, r.scale)
        assert np.max(inc) <= 1e-9, family
    # the fundamental-matrix cross-check: epipolar conics are line pairs
    assert r.conic_degeneracy <= 1e-10, r.conic_degeneracy


@pytest.mark.parametrize("family", FAMILIES)
def test_rectified_rows_agree_and_disparity_gives_the_depth(family: str) -> None:
    c0, c1 = _pair(family)
    rp = rectify(c0, c1)
    assert isinstance(rp.cam0, cameras.LinearCamera) and isinstance(rp.cam1, cameras.LinearCamera)
    # same maps (same rays), new retinas
    np.testing.assert_array_equal(rp.cam0.map, c0.map)
    np.testing.assert_array_equal(rp.cam1.map, c1.map)
    X = _common_points(rp)
    assert len(X) >= 100, len(X)
    u0, u1 = rp.cam0.project(X), rp.cam1.project(X)
    # the row invariant (issue: <= 1e-4 px; float64 geometry gives far less)
    assert np.max(np.abs(u0[:, 1] - u1[:, 1])) <= 1e-6
    # the epipolar plane of each row holds the point, and both rays (a second point on view 1's ray)
    L = rp.compatibility.scale
    for P in (rp.epipolar_plane(u0[:, 1]), rp.epipolar_plane(u1[:, 1])):
        assert np.max(np.abs(np.sum(P[:, :3] * X, axis=1) + P[:, 3])) <= 1e-9 * L
    o1, d1 = rp.cam1.rays(u1)
    Y = o1 + 2.0 * d1
    P = rp.epipolar_plane(u0[:, 1])
    assert np.max(np.abs(np.sum(P[:, :3] * Y, axis=1) + P[:, 3])) <= 1e-9 * L
    # disparity -> distance along view 0's ray from its retina (reference: |X - ray origin|, the cameras' rays)
    o0, d0 = rp.cam0.rays(u0)
    truth = np.linalg.norm(X - o0, axis=1)
    depth = rp.depth_from_disparity(u0, u0[:, 0] - u1[:, 0])
    assert np.max(np.abs(depth - truth) / truth) <= 1e-9
    np.testing.assert_allclose(rp.points_from_disparity(u0, u0[:, 0] - u1[:, 0]), X, rtol=0, atol=1e-8 * L)
    # and from view 1 (Middlebury's disp1, same sign): the distance along view 1's ray
    truth1 = np.linalg.norm(X - o1, axis=1)
    depth1 = rp.depth_from_disparity(u1, u0[:, 0] - u1[:, 0], view=1)
    assert np.max(np.abs(depth1 - truth1) / truth1) <= 1e-9


@pytest.mark.parametrize("family", FAMILIES)
def test_every_ray_of_a_row_passes_through_its_in_plane_centre(family: str) -> None:
    rp = rectify(*_pair(family))
    rows = np.array([0.5, 17.25, H - 0.5])
    for v in (0, 1):
        Q = rp.row_centres(v, rows)
        for j, py in enumerate(rows):
            px = np.linspace(0.0, W, 9)
            pix = np.stack([px, np.full_like(px, py)], axis=1)
            a = rp.row_position(v, px)
            g = rp.slopes(v, pix)
            # the in-plane line s - g t - a = 0 of each ray passes through Q = (s, t, w)
            s, t, w = Q[j]
            assert np.max(np.abs(s - g * t - a * w)) <= 1e-9 * (1 + np.max(np.abs(a))), (family, v, py)


def test_a_translated_pinhole_pair_is_its_own_rectification_and_obeys_middlebury() -> None:
    c0 = cameras.pinhole([0, 0, -1.0], retina=_retina(), width=W, height=H)
    B = 0.3
    c1 = c0.transformed(_translation(B * c0.ex / np.linalg.norm(c0.ex)))  # to the right: positive disparities
    rp = rectify(c0, c1)
    for a, b in ((rp.cam0, c0), (rp.cam1, c1)):
        assert (a.width, a.height) == (b.width, b.height)
        for x, y in ((a.retina_origin, b.retina_origin), (a.ex, b.ex), (a.ey, b.ey)):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
    # Middlebury 2014: Z = baseline f / (d + doffs), doffs = cx1 - cx0, Z along the retina normal from the centre
    i0, i1 = rp.cam0.intrinsics(), rp.cam1.intrinsics()
    f = i0["focal_length"][0]
    doffs = i1["principal_point"][0] - i0["principal_point"][0]
    X = _common_points(rp)
    u0, u1 = rp.cam0.project(X), rp.cam1.project(X)
    Z = (X - i0["centre"]) @ rp.cam0.normal
    np.testing.assert_allclose(B * f / (u0[:, 0] - u1[:, 0] + doffs), Z, rtol=1e-10)


def test_a_turned_pinhole_pair_gets_a_middlebury_doffs() -> None:
    rp = rectify(*_pair("pinhole/pinhole"))
    i0, i1 = rp.cam0.intrinsics(), rp.cam1.intrinsics()
    B = np.linalg.norm(i1["centre"] - i0["centre"])
    f = i0["focal_length"][0]
    np.testing.assert_allclose(i0["focal_length"], i1["focal_length"], rtol=1e-12)  # one plane, centres on l
    doffs = i1["principal_point"][0] - i0["principal_point"][0]
    X = _common_points(rp)
    u0, u1 = rp.cam0.project(X), rp.cam1.project(X)
    Z = (X - i0["centre"]) @ rp.cam0.normal
    np.testing.assert_allclose(B * f / (u0[:, 0] - u1[:, 0] + doffs), Z, rtol=1e-9)


@pytest.mark.parametrize("family", ["two-slit/two-slit", "pushbroom/pushbroom (one path)", "pencil/pencil"])
def test_the_stored_row_model_gives_the_depth_without_cameras(family: str) -> None:
    """The closed form written in docs/stereo-format.md, from row_model()'s arrays only, at row centres."""
    rp = rectify(*_pair(family))
    m = rp.row_model()
    rng = np.random.default_rng(2)
    j = rng.integers(0, H, 2000)
    px0 = np.stack([rng.uniform(0, W, 2000), j + 0.5], axis=1)
    o0, d0 = rp.cam0.rays(px0)
    X = o0 + rng.uniform(1, 8, (2000, 1)) * d0
    u1 = rp.cam1.project(X)
    ok = rp.cam1.in_image(u1) & rp.cam1.visible(X)
    assert ok.sum() >= 50
    px0, u1, X, o0, j = px0[ok], u1[ok], X[ok], o0[ok], j[ok]
    assert np.max(np.abs(u1[:, 1] - px0[:, 1])) <= 1e-6
    disp = px0[:, 0] - u1[:, 0]
    h, shift = float(m["pixel_size"]), float(m["shift"])
    a0 = px0[:, 0] * h
    a1 = a0 - h * (disp - shift)
    Q0, Q1 = m["Q0"][j], m["Q1"][j]
    g0 = (a0 * Q0[:, 2] - Q0[:, 0]) / -Q0[:, 1]
    g1 = (a1 * Q1[:, 2] - Q1[:, 0]) / -Q1[:, 1]
    depth = (a0 - a1) / (g1 - g0) * np.sqrt(1 + g0 ** 2)
    truth = np.linalg.norm(X - o0, axis=1)
    assert np.max(np.abs(depth - truth) / truth) <= 1e-9
    # the stored planes hold the points of their rows
    P = m["plane"][j]
    assert np.max(np.abs(np.sum(P[:, :3] * X, axis=1) + P[:, 3])) <= 1e-9 * rp.compatibility.scale


def test_along_track_pushbroom_depth_is_linear_in_disparity() -> None:
    """Both views are in-plane orthographic (centres at infinity, w = 0): tau = h (d - shift) / (g1 - g0)."""
    rp = rectify(*_pair("pushbroom/pushbroom (one path)"))
    Q0, Q1 = rp.row_centres(0, [3.5, 20.5]), rp.row_centres(1, [3.5, 20.5])
    assert np.max(np.abs(Q0[:, 2])) <= 1e-12 and np.max(np.abs(Q1[:, 2])) <= 1e-12
    px = np.array([[10.0, 20.5]] * 3)
    depth = rp.depth_from_disparity(px, np.array([1.0, 2.0, 3.0]) + rp.shift)
    np.testing.assert_allclose(depth, depth[0] * np.array([1.0, 2.0, 3.0]), rtol=1e-12)


# ------------------------------------------------------------------------------------------------ negatives
@pytest.mark.parametrize("seed", range(6))
def test_random_two_slit_pairs_are_not_compatible(seed: int) -> None:
    c0, c1 = make_camera("two-slit", 100 + seed), make_camera("two-slit", 200 + seed)
    r = stereo_compatible(c0, c1)
    assert not r and r.decided
    assert r.family is None and r.line is None
    assert "share no slit" in r.reason and "no doubly ruled quadric family either" in r.reason
    # the F cross-check agrees: the epipolar conics are proper conics
    assert r.conic_degeneracy > 1e-6, r.conic_degeneracy
    with pytest.raises(cameras.CameraError, match="not a stereo-compatible pair"):
        rectify(c0, c1)


@pytest.mark.parametrize("kinds", [("two-slit", "pencil"), ("pencil", "two-slit"), ("pencil", "pencil"),
                                   ("pushbroom", "pencil")])
def test_random_pairs_with_a_pencil_say_no(kinds: tuple[str, str]) -> None:
    r = stereo_compatible(make_camera(kinds[0], 1), make_camera(kinds[1], 2))
    assert not r and r.decided
    assert "share no" in r.reason and "no doubly ruled quadric family either" in r.reason


@pytest.mark.parametrize("other", ["oblique", "pinhole", "two-slit", "pencil"])
def test_random_oblique_pairs_say_no_with_the_reason(other: str) -> None:
    r = stereo_compatible(make_camera("oblique", 3), make_camera(other, 4))
    assert not r and r.decided and "oblique" in r.reason
    if other != "pinhole":
        assert "no doubly ruled quadric family either" in r.reason
    else:
        assert "cannot fill a quadric's regulus" in r.reason


def test_a_pinhole_off_the_slit_is_refused_with_the_distance() -> None:
    c0 = cameras.pinhole([0, 0.1, -1.0], retina=_retina(), width=W, height=H)
    c1 = cameras.two_slit(([0.4, 0, -1.0], [1.0, 0, 0]), ([0.4, 0, -2.5], [0, 1.0, 0]), retina=_retina(),
                          width=W, height=H)
    r = stereo_compatible(c0, c1)
    assert not r and r.decided and "passes through the pinhole's centre" in r.reason
    assert "0.05 L" in r.reason  # 0.1 units off, L = 2 (the retina's width)


def test_no_parallax_pairs_are_refused() -> None:
    s1, s2 = ([0, 0, -1.0], [0, 1.0, 0]), ([0, 0, -2.5], [1.0, 0, 0])
    c0 = cameras.two_slit(s1, s2, retina=_retina(), width=W, height=H)
    c1 = cameras.two_slit(s2, s1, retina=_retina(dx=0.1), width=W, height=H)  # same rays, other retina
    r = stereo_compatible(c0, c1)
    assert not r and "same rays" in r.reason
    p0 = cameras.pinhole([0, 0, -1.0], retina=_retina(), width=W, height=H)
    p1 = cameras.pinhole([0, 0, -1.0], retina=_retina(dx=0.2, turn=0.1), width=W, height=H)
    assert not stereo_compatible(p0, p1)


def test_the_tolerance_is_explicit_and_scale_free() -> None:
    c0, c1 = _pair("two-slit/two-slit")
    r = stereo_compatible(c0, c1)
    # the same set-up 1000 times larger and 1e4 units away: the same answer
    S = np.diag([1000.0, 1000.0, 1000.0, 1.0])
    S[:3, 3] = [1e4, -2e4, 5e3]
    big = stereo_compatible(c0.transformed(S), c1.transformed(S))
    assert big and big.case == r.case and big.scale == pytest.approx(1000 * r.scale, rel=1e-9)
    # view 1's shared slit moved off by 1e-6 of the set-up size: refused at the default rtol, accepted at 1e-5
    s2 = ([0, 1e-6 * r.scale, -2.5], [1.0, 0, 0])
    d0 = cameras.two_slit(([0, 0, -1.0], [0, 1.0, 0]), ([0, 0, -2.5], [1.0, 0, 0]), retina=_retina(), width=W,
                          height=H)
    d1 = cameras.two_slit(([0.35, 0, -1.0], [0, 1.0, 0]), s2, retina=_retina(dx=0.35), width=W, height=H)
    assert not stereo_compatible(d0, d1)
    assert stereo_compatible(d0, d1, rtol=1e-5)


def _quadric_pencil(lines: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The quadrics (symmetric 4x4) holding the given lines: null space of the conditions X^T Q X = 0."""
    rows = []
    for p, d in lines:
        for t in np.linspace(-2, 2, 5):
            X = np.append(np.asarray(p) + t * np.asarray(d), 1.0)
            rows.append(np.outer(X, X)[np.triu_indices(4)] * np.where(np.eye(4)[np.triu_indices(4)] > 0, 1, 2))
    _, s, vt = np.linalg.svd(np.array(rows))
    assert s[-3] > 1e-6 * s[0] and s[-2] < 1e-10 * s[0]  # exactly a pencil (2-dimensional null space)
    out = []
    for v in vt[-2:]:
        Q = np.zeros((4, 4))
        Q[np.triu_indices(4)] = v
        out.append(Q + Q.T - np.diag(np.diag(Q)))
    return np.array(out)


def test_a_skew_quadrilateral_of_slits_is_a_quadric_family_checked_on_the_rays() -> None:
    s1, s2 = (np.array([0, 0, -1.0]), np.array([0, 1.0, 0])), (np.array([0, 0, -2.5]), np.array([1.0, 0, 0]))
    P1, P2, P3, P4 = (np.array(v) for v in ([0, 0.3, -1.0], [0.5, 0, -2.5], [0, -0.4, -1.0], [-0.6, 0, -2.5]))
    t1, t2 = (P1, P2 - P1), (P3, P4 - P3)  # each meets s1 and s2
    c0 = cameras.two_slit(s1, s2, retina=_retina(), width=W, height=H)
    c1 = cameras.two_slit(t1, t2, retina=_retina(), width=W, height=H)
    r = stereo_compatible(c0, c1)
    assert r and r.family == "quadrics" and not r.rectifiable and r.line is None
    assert "skew quadrilateral" in r.case
    with pytest.raises(cameras.CameraError, match="not planes"):
        rectify(c0, c1)
    # independent check of the claim: the quadric of the pencil through X holds both rays through X
    Qa, Qb = _quadric_pencil([s1, s2, t1, t2])
    _, X = scene_points(c0, 400, 9)
    u1 = c1.project(X)
    X = X[c1.in_image(u1) & c1.visible(X)]
    assert len(X) > 50
    Xh = np.append(X, np.ones((len(X), 1)), axis=1)
    lam = -np.einsum("ni,ij,nj->n", Xh, Qa, Xh) / np.einsum("ni,ij,nj->n", Xh, Qb, Xh)
    for cam in (c0, c1):
        o, d = cam.rays(cam.project(X))
        for t in (0.5, 3.0):
            Y = np.append(o + t * d, np.ones((len(X), 1)), axis=1)
            val = np.einsum("ni,nij,nj->n", Y, Qa[None] + lam[:, None, None] * Qb[None], Y)
            scale = np.linalg.norm(Qa) + np.abs(lam) * np.linalg.norm(Qb)
            assert np.max(np.abs(val) / scale / np.sum(Y * Y, axis=1)) <= 1e-9


def _clifford_pair(world: np.ndarray) -> tuple[cameras.LinearCamera, cameras.LinearCamera]:
    """Oblique cameras with maps diag(S, S) and diag(S, -S) (left and right Clifford parallels), moved by ``world``."""
    S = np.array([[0.0, -1.0], [1.0, 0.0]])
    J0, J1 = np.zeros((4, 4)), np.zeros((4, 4))
    J0[:2, :2], J0[2:, 2:] = S, S
    J1[:2, :2], J1[2:, 2:] = S, -S
    r0 = cameras.look_at_retina([0, 0, 0.2], [0, 0, 1.2], [0, 1, 0], 0.5, W, H)
    r1 = cameras.look_at_retina([0.1, 0, 0.2], [0.1, 0, 1.2], [0, 1, 0], 0.5, W, H)
    c0 = cameras.from_map(J0, retina=r0, width=W, height=H).transformed(world)
    c1 = cameras.from_map(J1, retina=r1, width=W, height=H).transformed(world)
    return c0, c1


def test_an_oblique_clifford_pair_is_a_quadric_family_checked_on_the_rays() -> None:
    world = random_rigid(np.random.default_rng(11))
    c0, c1 = _clifford_pair(world)
    assert c0.type == c1.type == "oblique"
    r = stereo_compatible(c0, c1)
    assert r and r.family == "quadrics" and r.decided and not r.rectifiable
    with pytest.raises(cameras.CameraError, match="not planes"):
        rectify(c0, c1)
    # independent check: in the set-up's own coordinates the surfaces are x^2 + y^2 = t (z^2 + w^2); the one
    # through X holds the rays of both cameras through X
    _, X = scene_points(c0, 300, 4)
    u1 = c1.project(X)
    X = X[c1.in_image(u1) & c1.visible(X)]
    assert len(X) > 50
    inv = np.linalg.inv(world)

    def local(P: np.ndarray) -> np.ndarray:
        return np.append(P, np.ones((len(P), 1)), axis=1) @ inv.T

    Xl = local(X)
    t = (Xl[:, 0] ** 2 + Xl[:, 1] ** 2) / (Xl[:, 2] ** 2 + Xl[:, 3] ** 2)
    for cam in (c0, c1):
        o, d = cam.rays(cam.project(X))
        for step in (0.3, 2.0):
            Y = local(o + step * d)
            val = (Y[:, 0] ** 2 + Y[:, 1] ** 2) - t * (Y[:, 2] ** 2 + Y[:, 3] ** 2)
            assert np.max(np.abs(val) / np.sum(Y * Y, axis=1)) <= 1e-9
    # the same map twice (left/left parallels, another retina): one congruence, no parallax
    S = np.array([[0.0, -1.0], [1.0, 0.0]])
    J = np.zeros((4, 4))
    J[:2, :2], J[2:, 2:] = S, S
    c1b = cameras.from_map(J, retina=cameras.look_at_retina([0.1, 0, 0.2], [0.1, 0, 1.2], [0, 1, 0], 0.5, W, H),
                           width=W, height=H).transformed(world)
    r = stereo_compatible(c0, c1b)
    assert not r and "same rays" in r.reason


# ------------------------------------------------------------------------------------------------ bad input
def test_wrong_types_name_the_argument() -> None:
    c = make_camera("two-slit", 1)
    with pytest.raises(TypeError, match="`cam0`: expected a cameras.LinearCamera, got str"):
        stereo_compatible("cam.json", c)
    with pytest.raises(TypeError, match="`cam1`: expected a cameras.LinearCamera, got int"):
        rectify(c, 3)
    with pytest.raises(TypeError, match="`rtol`"):
        stereo_compatible(c, c, rtol="tight")
    with pytest.raises(cameras.CameraError, match=r"`rtol`: expected a relative tolerance in \(0, 0.1\), got -1"):
        stereo_compatible(c, c, rtol=-1)
    rp = rectify(*_pair("two-slit/two-slit"))
    with pytest.raises(cameras.CameraError, match="`view`: expected 0 or 1, got 2"):
        rp.row_centres(2, [1.0])
    with pytest.raises(cameras.CameraError, match="`view`: expected 0 or 1, got 3"):
        rp.depth_from_disparity([[1.0, 2.0]], [1.0], view=3)
    with pytest.raises(cameras.CameraError, match="`pixels`: expected shape"):
        rp.depth_from_disparity([1.0, 2.0, 3.0], [1.0])
    with pytest.raises(cameras.CameraError, match="`pixel_size`"):
        rectify(*_pair("two-slit/two-slit"), pixel_size=-1.0)


def test_motion_along_the_viewing_direction_needs_resampling() -> None:
    c0 = cameras.pinhole([0, 0, -1.0], retina=_retina(), width=W, height=H)
    c1 = c0.transformed(_translation([0.0, 0.0, 0.5]))
    assert stereo_compatible(c0, c1)  # the baseline is a shared line...
    with pytest.raises(cameras.CameraError, match="resampling"):
        rectify(c0, c1)  # ...but no retina parallel to it sees the image


@pytest.mark.parametrize("kind", ["pinhole", "two-slit", "pushbroom", "pencil"])
def test_stereo_partner_makes_a_rectifiable_pair_of_each_kind(kind: str) -> None:
    c0 = cameras.look_at(kind, [0.3, 0.2, 4.0], [0, 0, 0], width=W, height=H)
    c1 = stereo_partner(c0, 0.25)
    r = stereo_compatible(c0, c1)
    assert r and r.family == "planes", r.reason
    rp = rectify(c0, c1)
    _, X = scene_points(rp.cam0, 2000, 6)
    u1 = rp.cam1.project(X)
    ok = rp.cam1.in_image(u1) & rp.cam1.visible(X)
    assert ok.sum() > 100
    u0 = rp.cam0.project(X[ok])
    assert np.max(np.abs(u0[:, 1] - u1[ok, 1])) <= 1e-6
    # view 1 on the right, translated crops of one another: Middlebury's positive disparities (for the pushbroom
    # the rows run down the original image, and view 1 is still put on the right)
    assert np.all(u0[:, 0] - u1[ok, 0] > 0)


def test_stereo_partner_refuses_what_it_cannot_pair() -> None:
    with pytest.raises(cameras.CameraError, match="oblique"):
        stereo_partner(make_camera("oblique", 1), 0.2)
    with pytest.raises(cameras.CameraError, match="same rays"):
        stereo_partner(make_camera("orthographic", 1), 0.2)
    with pytest.raises(cameras.CameraError, match="`baseline`: expected a finite non-zero"):
        stereo_partner(make_camera("pinhole", 1), 0.0)
    with pytest.raises(TypeError, match="`baseline`"):
        stereo_partner(make_camera("pinhole", 1), "0.2")
    with pytest.raises(TypeError, match="`cam`"):
        stereo_partner(None, 0.2)
    pb = cameras.look_at("pushbroom", [0, 0, 4.0], [0, 0, 0], width=W, height=H)
    with pytest.raises(cameras.CameraError, match="along the pushbroom's path"):
        stereo_partner(pb, 0.2, direction=pb.ex)
    xs = cameras.look_at("two-slit", [0, 0, 4.0], [0, 0, 0], width=W, height=H)
    with pytest.raises(cameras.CameraError, match="`direction`: expected the direction of the camera's slits"):
        stereo_partner(xs, 0.2, direction=[0, 0, 1.0])
    # the vertical slit works too: rows then run down the original image
    assert stereo_compatible(xs, stereo_partner(xs, 0.2, direction=xs.ey))


@pytest.mark.parametrize("family", ["pinhole/two-slit", "two-slit/pencil", "pinhole/pinhole", "two-slit/two-slit"])
def test_in_row_epipoles_are_where_both_views_see_along_one_ray(family: str) -> None:
    rp = rectify(*_pair(family))
    rows = np.array([2.5, 23.5, 40.5])
    E = rp.row_epipoles(rows)
    if family in ("pinhole/pinhole", "two-slit/two-slit"):
        # centres on l or translated along it: the line Q0 Q1 is parallel to the rows
        assert np.all(np.isinf(E) | (np.abs(E) > 1e6))
        return
    assert np.all(np.isfinite(E))
    for (e0, e1), py in zip(E, rows):
        g0 = rp.slopes(0, [[e0, py]])
        g1 = rp.slopes(1, [[e1, py]])
        # the same ray: same retina point (a0 = a1) and same slope
        np.testing.assert_allclose(rp.row_position(0, e0), rp.row_position(1, e1), rtol=0, atol=1e-12)
        np.testing.assert_allclose(g0, g1, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("kind", ["two-slit", "pushbroom", "pencil"])
def test_pairs_translated_along_the_line_are_per_row_middlebury_pairs(kind: str) -> None:
    """docs/stereo-format.md: tau + f(py) h = f(py) B / (d + doffs), doffs = B / h - shift = 0 for stereo_partner."""
    B = 0.25
    c0 = cameras.look_at(kind, [0.3, 0.2, 4.0], [0, 0, 0], width=W, height=H)
    rp = rectify(c0, stereo_partner(c0, B))
    h = rp.pixel_size
    assert abs(B / h - rp.shift) <= 1e-9 * rp.shift  # translated crops
    _, X = scene_points(rp.cam0, 2000, 8)
    u1 = rp.cam1.project(X)
    X = X[rp.cam1.in_image(u1) & rp.cam1.visible(X)]
    u0, u1 = rp.cam0.project(X), rp.cam1.project(X)
    Q0, Q1 = rp.row_centres(0, u0[:, 1]), rp.row_centres(1, u0[:, 1])
    # both centres finite, at the same distance from the row, B apart along it
    np.testing.assert_allclose(Q1[:, 0] / Q1[:, 2] - Q0[:, 0] / Q0[:, 2], B, rtol=1e-9)
    np.testing.assert_allclose(Q1[:, 1] / Q1[:, 2], Q0[:, 1] / Q0[:, 2], rtol=1e-9)
    f = -Q0[:, 1] / Q0[:, 2] / h
    # reference tau: the point's own coordinate along e_t from the row origin (world geometry, no disparity)
    tau = np.sum((X - rp.row_origin(u0[:, 1])) * rp.row_normal_axis(u0[:, 1]), axis=1)
    d = u0[:, 0] - u1[:, 0]
    np.testing.assert_allclose(tau + f * h, f * B / d, rtol=1e-9)
    if kind == "pushbroom":  # across-track: one focal length for every row, an ordinary pinhole-like pair
        assert np.ptp(f) <= 1e-9 * np.max(f)


def test_a_pushbroom_moved_along_its_path_has_no_parallax() -> None:
    pb = cameras.look_at("pushbroom", [0, 0, 4.0], [0, 0, 0], width=W, height=H)
    r = stereo_compatible(pb, pb.transformed(_translation(0.3 * pb.ex / np.linalg.norm(pb.ex))))
    assert not r and "same rays" in r.reason


# ----------------------------------------------------------------------- stereo_partner for mixed kinds (issue 26)
MIXED_KINDS = ("pinhole", "two-slit", "pushbroom", "pencil")


@pytest.mark.parametrize("k0, k1", [(a, b) for a in MIXED_KINDS for b in MIXED_KINDS if a != b])
def test_stereo_partner_moves_a_camera_of_another_kind_to_share_a_line(k0, k1):
    from cameras.epipolar import rectify, stereo_compatible, stereo_partner

    eye, target = [0.1, 0.05, 1.9], [0.0, 0.0, -4.0]
    c0 = cameras.look_at(k0, eye, target, fov=60, width=64, height=48, extent=1.9)
    placed = cameras.look_at(k1, eye, target, fov=60, width=64, height=48, extent=1.9)
    c1 = stereo_partner(c0, 0.3, partner=placed)
    assert c1.type == k1
    # a translation of the placed camera: the same map up to conjugation, the same retina axes
    t = c1.retina_origin - placed.retina_origin
    np.testing.assert_allclose(c1.ex, placed.ex, atol=1e-15)
    T = np.eye(4)
    T[:3, 3] = t
    np.testing.assert_allclose(placed.transformed(T).map, c1.map, atol=1e-12)
    comp = stereo_compatible(c0, c1)
    assert comp and comp.family == "planes"
    # the shared line: the translation's component along it is the baseline (view 1 on the right: along ex)
    d = comp.line[:3] / np.linalg.norm(comp.line[:3])
    d = d if d @ c0.ex > 0 else -d
    assert t @ d == pytest.approx(0.3, rel=1e-9)
    rp = rectify(c0, c1, width=64, height=48)
    px = np.random.default_rng(1).uniform([0, 0], [rp.width, rp.height], (2000, 2))
    o, dirs = rp.cam0.rays(px)
    X = o + np.random.default_rng(2).uniform(1, 6, (2000, 1)) * dirs
    u0, u1 = rp.cam0.project(X), rp.cam1.project(X)
    assert np.abs(u0[:, 1] - u1[:, 1]).max() < 1e-8  # rows (reference: exact geometry; measured ~1e-13)


@pytest.mark.parametrize("k0, k1, msg", [
    ("pinhole", "oblique", "no finite line or centre"),
    ("orthographic", "two-slit", "no finite line or centre"),
    ("pinhole", "pinhole", "same-kind pair"),
])
def test_stereo_partner_refuses_mixed_pairs_it_cannot_make(k0, k1, msg):
    from cameras.epipolar import stereo_partner

    c0 = cameras.look_at(k0, [0, 0, 2.0], [0, 0, -4.0], width=32, height=24)
    c1 = cameras.look_at(k1, [0, 0, 2.0], [0, 0, -4.0], width=32, height=24)
    with pytest.raises(cameras.CameraError, match=msg):
        stereo_partner(c0, 0.2, partner=c1)


def test_stereo_partner_refuses_lines_that_are_not_parallel_and_a_direction_with_a_partner():
    from cameras.epipolar import stereo_partner

    c0 = cameras.look_at("two-slit", [0, 0, 2.0], [0, 0, -4.0], width=32, height=24)
    # a pencil whose axis is turned 40 degrees about the viewing axis: parallel to neither slit
    R = np.eye(4)
    a = np.radians(40)
    R[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    c1 = cameras.look_at("pencil", [0, 0, 0.0], [0, 0, -6.0], width=32, height=24).transformed(R)
    with pytest.raises(cameras.CameraError, match="parallel"):
        stereo_partner(c0, 0.2, partner=c1)
    with pytest.raises(cameras.CameraError, match="direction"):
        stereo_partner(c0, 0.2, partner=cameras.look_at("pinhole", [0, 0, 2.0], [0, 0, -4.0], width=32, height=24),
                       direction=[1.0, 0, 0])


def _mixed_rectified(k0, k1):
    from cameras.epipolar import rectify, stereo_partner

    eye, target = [0.1, 0.05, 1.9], [0.0, 0.0, -4.0]
    c0 = cameras.look_at(k0, eye, target, fov=60, width=64, height=48, extent=1.9)
    placed = cameras.look_at(k1, eye, target, fov=60, width=64, height=48, extent=1.9)
    return rectify(c0, stereo_partner(c0, 0.3, partner=placed), width=64, height=48)


@pytest.mark.parametrize("k0, k1", [(a, b) for a in MIXED_KINDS for b in MIXED_KINDS if a != b])
def test_matched_columns_keep_the_rows_and_match_the_row_scale(k0, k1):
    # view 1's columns matched to view 0's on scene points (RectifiedPair.matched_columns): an affine change of view
    # 1's column only, checked against the cameras' own projections (not the closed forms under test)
    from renderer.products.stereo.freespace import shrunk
    from renderer.products.stereo.rectified import rectification_of

    rp = _mixed_rectified(k0, k1)
    rng = np.random.default_rng(3)
    px = rng.uniform([0, 0], [rp.width, rp.height], (3000, 2))
    o, dirs = rp.cam0.rays(px)
    X = o + rng.uniform(2, 6, (3000, 1)) * dirs
    m = rp.matched_columns(X)
    assert m.scale1 != pytest.approx(1.0, abs=1e-3) or k0 in ("pinhole", "pencil") and k1 in ("pinhole", "pencil")
    np.testing.assert_array_equal(m.cam0.retina_origin, rp.cam0.retina_origin)  # view 0 untouched
    np.testing.assert_array_equal(m.cam1.map, rp.cam1.map)  # view 1's rays untouched
    u0, u1 = m.cam0.project(X), m.cam1.project(X)
    assert np.abs(u0[:, 1] - u1[:, 1]).max() < 1e-8  # rows (exact geometry; measured ~1e-13)
    d = u0[:, 0] - u1[:, 0]
    assert d.min() == pytest.approx(2.0, abs=1e-9)  # the smallest disparity is the margin, 2 px
    # the row scale: d px1 / d px0 by a finite step along the row against column_scale; its median over X is 1
    py, tau = m.in_plane_depth(X)
    np.testing.assert_allclose(py, u0[:, 1], atol=1e-9)
    step = 1e-4 * m.e_s
    num = (m.cam1.project(X + step)[:, 0] - u1[:, 0]) / (m.cam0.project(X + step)[:, 0] - u0[:, 0])
    cs = m.column_scale(py, tau)
    np.testing.assert_allclose(cs, num, rtol=1e-5)
    assert np.median(cs) == pytest.approx(1.0, rel=1e-6)
    # disparity to depth in both views (away from the in-row epipoles, where depth is undetermined)
    e = m.row_epipoles(u0[:, 1])
    far = (np.abs(u0[:, 0] - e[:, 0]) > 2) & (np.abs(u1[:, 0] - e[:, 1]) > 2)
    o1, dirs1 = m.cam1.rays(u1)
    for v, (u, oo, dd) in enumerate(((u0, o, dirs), (u1, o1, dirs1))):
        true = np.linalg.norm(X - oo, axis=1) / np.linalg.norm(dd, axis=1)
        np.testing.assert_allclose(m.depth_from_disparity(u, d, view=v)[far], true[far], rtol=1e-9)
    # the epipole of a row is seen by both views along one ray: view 1's column of it follows scale1
    fin = np.isfinite(e[:, 0])
    if fin.any():
        oe, de = m.cam0.rays(np.stack([e[fin, 0], u0[fin, 1]], 1))
        np.testing.assert_allclose(m.cam1.project(oe + 3 * de)[:, 0], e[fin, 1], atol=1e-6)
    # the dataset's rebuild of a rectified pair holds it exactly, also with both retinas scaled about their centres
    back = rectification_of(m.cam0, m.cam1)
    assert back.scale1 == pytest.approx(m.scale1, rel=1e-12) and back.shift == pytest.approx(m.shift, rel=1e-12)
    a, b = shrunk(m.cam0, 0.8), shrunk(m.cam1, 0.8)
    s = rectification_of(a, b)
    ua, ub = s.cam0.project(X), s.cam1.project(X)
    assert np.abs(ua[:, 1] - ub[:, 1]).max() < 1e-8
    np.testing.assert_allclose(s.depth_from_disparity(ua, ua[:, 0] - ub[:, 0])[far], np.linalg.norm(
        X - s.cam0.rays(ua)[0], axis=1)[far] / np.linalg.norm(s.cam0.rays(ua)[1], axis=1)[far], rtol=1e-9)


def test_a_camera_pair_off_the_rows_is_not_taken_for_rectified():
    from renderer.errors import RendererError
    from renderer.products.stereo.rectified import rectification_of

    m = _mixed_rectified("pinhole", "two-slit").with_columns(0.5, 10.0)
    c1 = m.cam1
    moved = cameras.LinearCamera(c1.map, c1.retina_origin + 0.01 * c1.ey, c1.ex, c1.ey, c1.width, c1.height)
    with pytest.raises(RendererError, match="view 1's row origin"):
        rectification_of(m.cam0, moved)
    with pytest.raises(cameras.CameraError, match="`scale1`"):
        m.with_columns(0.0, 1.0)

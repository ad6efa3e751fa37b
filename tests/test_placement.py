"""Placement- and scale-invariant geometry: every kind, anywhere, any size, any overall scale of the map."""

import warnings

import numpy as np
import pytest
from conftest import KINDS, make_camera

import cameras
from cameras import IllConditionedWarning, NotAdmissibleError, classify

N_PLACEMENTS = 40


def similarity(rng: np.random.Generator, distance: float, scale: float) -> np.ndarray:
    """A random rotation, uniform ``scale`` and a translation of length ``distance`` (4x4)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    d = rng.standard_normal(3)
    T = np.eye(4)
    T[:3, :3] = q * scale
    T[:3, 3] = distance * d / np.linalg.norm(d)
    return T


def placements(seed: int, n: int = N_PLACEMENTS):
    """``n`` (distance, retina width) pairs: |position| log-uniform in [1e-3, 1e6], width in [1e-4, 1e4],
    with position / width <= 1e6 (beyond, the map's own float64 entries cannot hold the camera: see
    docs/precision.md)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        dist = 10 ** rng.uniform(-3, 6)
        width = 10 ** rng.uniform(-4, 4)
        if dist / width <= 1e6:
            out.append((dist, width))
    # the corners of the box
    out += [(1e6, 1.0), (1e6, 1e4), (1e2, 1e-4), (0.0, 1e-4), (0.0, 1e4), (1e6, 1e6 / 1e6)]
    return rng, out


def float64_bound(cam: cameras.LinearCamera) -> float:
    """What float64 can promise for the reprojection (pixels): the world map's entries are rounded to
    ``eps (distance / size)^2`` relative in the camera's own frame (docs/precision.md), about that times
    the image width in pixels."""
    size = np.linalg.norm(cam.ex) * cam.width
    dist = np.linalg.norm(cam.retina_origin)
    return 1e-7 + 2 * np.finfo(float).eps * cam.width * (dist / size) ** 2


def reprojection(cam: cameras.LinearCamera, seed: int = 5) -> float:
    """Largest |project(point on the ray of px) - px| over random pixels, float64 (pixels)."""
    rng = np.random.default_rng(seed)
    px = rng.uniform([0, 0], [cam.width, cam.height], (200, 2))
    o, d = cam.rays(px)
    size = np.linalg.norm(cam.ex) * cam.width
    t = size * rng.uniform(0.5, 5, (200, 1))
    return float(np.max(np.linalg.norm(cam.project(o + t * d) - px, axis=1)))


@pytest.mark.parametrize("kind", KINDS)
def test_any_placement_and_size(kind):
    """The same camera moved anywhere (|position| to 1e6) and resized (retina 1e-4 to 1e4 wide): same kind,
    same type, no warning up to 1e5 sizes from the origin, and rays that project back onto their pixels."""
    base = make_camera(kind, seed=3, world=False)
    width0 = np.linalg.norm(base.ex) * base.width
    rng, cases = placements(11)
    for dist, width in cases:
        T = similarity(rng, dist, width / width0)
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always", IllConditionedWarning)
            cam = base.transformed(T)
        assert cam.type == kind, (dist, width)
        # up to 1e5 times its size from the origin a camera is exact to 1e-6 (no warning); at 1e6 its map
        # says that its float64 entries hold it to about 1e-3
        if dist / width <= 1e5:
            assert not rec, (dist, width, str(rec[0].message))
        else:
            assert all("imprecise" in str(w.message) for w in rec)
        assert cam.classification.condition < 1e3, (dist, width, cam.classification.condition)
        # float64 reprojection: the camera is still the same camera, to within rounding of its placement
        assert reprojection(cam) < float64_bound(cam), (dist, width)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("scale", [1e-300, 1e-100, 1e-30, 1e-8, 1e8, 1e30, 1e100, 1e154, 1e300])
def test_overall_scale_of_the_map(kind, scale):
    """``s A`` is the same camera as ``A`` for any ``s``: classify and the camera constructor agree."""
    cam = make_camera(kind, seed=4)
    assert classify(cam.map * scale).kind == cam.kind
    assert classify(-cam.map * scale).kind == cam.kind
    moved = cameras.LinearCamera(cam.map * scale, cam.retina_origin, cam.ex, cam.ey, cam.width, cam.height)
    assert moved.type == cam.type
    px = np.array([[3.5, 7.25], [40.0, 30.0]])
    np.testing.assert_allclose(moved.rays(px)[1], cam.rays(px)[1], atol=1e-9)


@pytest.mark.parametrize("kind", cameras.VIEW_KINDS)
@pytest.mark.parametrize("distance", [1, 100, 800, 1e4, 1e5, 1e6])
def test_look_at_far_from_the_origin(kind, distance):
    """The issue's failing cases: look_at at distance 100 (two-slit), 800 (pencil), 1e4 (pinhole,
    orthographic), and further."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always", IllConditionedWarning)
        cam = cameras.look_at(kind, [0, 0, -distance], [0, 0, 0], fov=39.3, width=64, height=64)
    assert cam.type == kind
    # the two-slit's slits stay 1 and 2.5 units behind its 0.7-unit retina: at 1e6 its map is uncertain to
    # about 3e-3 and says so
    assert all("imprecise" in str(w.message) for w in rec) and (not rec or distance >= 1e6)
    assert reprojection(cam) < float64_bound(cam)


@pytest.mark.parametrize("kind", cameras.VIEW_KINDS)
def test_look_at_cornell_box_view(kind):
    """The canonical Cornell box's eye (278, 273, -800) looking at (278, 273, 0), small retina."""
    cam = cameras.look_at(kind, [278, 273, -800], [278, 273, 0], fov=39.3, width=128, height=128)
    assert cam.type == kind
    assert reprojection(cam) < float64_bound(cam)


@pytest.mark.parametrize("scale", [1e154, 1e-300, 1e200, 1e-200])
def test_two_slit_map_scaled(scale):
    """Called "a multiple of the identity" before (overflow / underflow of the normalization)."""
    cam = cameras.look_at("two-slit", [0, 0, -4], [0, 0, 0], fov=39.3, width=64, height=64)
    c = classify(cam.map * scale)
    assert c.kind == "two-slit"
    # the decomposition is of the scaled map itself
    np.testing.assert_allclose(c.basis @ c.reduced @ np.linalg.inv(c.basis) / scale, cam.map,
                               atol=1e-9 * np.abs(cam.map).max())


@pytest.mark.parametrize("kind", KINDS)
def test_constructors_far_away(kind):
    """Each typed constructor, given its geometry directly in world coordinates 1e5 units away (no
    `transformed`), builds the camera of that kind."""
    off = np.array([3e4, -8e4, 5e4])
    retina = cameras.look_at_retina(off, off + [0, 0, 1.0], [0, 1, 0], 2.0, 64, 48)
    if kind == "pinhole":
        cam = cameras.pinhole(off + [0, 0, -1.5], retina=retina, width=64, height=48)
    elif kind == "orthographic":
        cam = cameras.orthographic([0.1, 0.05, 1], retina=retina, width=64, height=48)
    elif kind == "two-slit":
        cam = cameras.two_slit((off + [0, 0, -1.0], [0, 1, 0]), (off + [0, 0, -2.0], [1, 0, 0]), retina=retina,
                               width=64, height=48)
    elif kind == "pushbroom":
        cam = cameras.pushbroom((off + [0, 0, -1.0], [1, 0, 0]), retina=retina, width=64, height=48)
    elif kind == "pencil":
        cam = cameras.pencil((off + [0, 0, -1.0], [1, 0, 0]), plane_direction=[0, 0, 1], twist=0.3,
                             retina=retina, width=64, height=48)
    else:
        cam = cameras.oblique(off, [0, 0, 1.0], twist=0.25, retina=retina, width=64, height=48)
    assert cam.type == kind
    assert reprojection(cam) < float64_bound(cam)


def test_slits_that_meet_are_refused_anywhere():
    """Skewness is judged by the distance between the slits, not by Plücker moments that grow with the
    position: slits that meet are refused at 1e6, skew slits 1e-3 apart are accepted there."""
    off = np.array([1e6, 0, 0])
    retina = cameras.look_at_retina(off, off + [0, 0, 1.0], [0, 1, 0], 2.0, 64, 48)
    with pytest.raises(cameras.CameraError, match="meet"):
        cameras.two_slit((off + [0, 0, -1.0], [0, 1, 0]), (off + [0, 0, -1.0], [1, 0, 0]), retina=retina,
                         width=64, height=48)
    cam = cameras.two_slit((off + [0, 0, -1.0], [0, 1, 0]), (off + [0, 0, -1.5], [1, 0, 0]), retina=retina,
                           width=64, height=48)
    assert cam.type == "two-slit"


@pytest.mark.parametrize("distance", [0.0, 1e3, 1e6])
def test_degenerate_maps_are_still_refused(distance):
    """(X-a)^2 with a 3-dimensional eigenspace, a multiple of the identity and a generic matrix: refused
    wherever they are placed and however they are scaled."""
    rng = np.random.default_rng(7)
    T = similarity(rng, distance, 1.0)
    Ti = np.linalg.inv(T)
    degenerate = np.diag([2.0, 2, 2, 2])
    degenerate[3, 2] = 1.0
    for A, what in ((degenerate, "degenerate|not admissible"), (3 * np.eye(4), "identity"),
                    (np.diag([1.0, 2, 3, 4]), "degree 3 or 4")):
        for s in (1.0, 1e-200, 1e200):
            M = s * (T @ A @ Ti)
            with pytest.raises(NotAdmissibleError, match=what):
                c = classify(M)
                if not c.is_camera:
                    raise NotAdmissibleError("degenerate")


def nearly_parallel_slits(angle: float) -> np.ndarray:
    """A two-slit whose slits, one unit apart, are ``angle`` radians from parallel (nearly meeting at
    infinity): close to a degenerate map whatever the frame."""
    return cameras.constructors._two_slit_map(
        np.stack([[0, 0, -1.0, 1], [1.0, 0, 0, 0]], axis=1),
        np.stack([[0, 0, -2.0, 1], [np.cos(angle), np.sin(angle), 0, 0]], axis=1), ("slit1", "slit2"))


@pytest.mark.parametrize("angle", [1e-2, 3e-3])
@pytest.mark.parametrize("distance", [0.0, 1e3])
def test_near_degenerate_warns_with_condition_number(angle, distance):
    """Nearly parallel slits: still a two-slit (not a wrong kind), with a warning naming the condition
    number, wherever the map is placed."""
    T = similarity(np.random.default_rng(2), distance, 1.0)
    A = T @ nearly_parallel_slits(angle) @ np.linalg.inv(T)
    with pytest.warns(IllConditionedWarning, match="condition number") as rec:
        c = classify(A)
    assert c.kind == "two-slit"
    assert 0.1 / angle < c.condition < 10 / angle
    assert f"{c.condition:.3g}" in str(rec[0].message)


def test_closer_to_degenerate_than_the_tolerance():
    """Slits 1e-5 rad from parallel are within rtol = 1e-7 of a degenerate map (refused, as degenerate
    maps are); a finer rtol decides it, with the warning."""
    A = nearly_parallel_slits(1e-5)
    assert classify(A).kind in ("degenerate", "pencil")
    with pytest.warns(IllConditionedWarning):
        assert classify(A, rtol=1e-13).kind == "two-slit"


def test_float64_limit_is_refused_with_a_reason():
    """A camera 1e-4 wide placed 1e7 away: its map's entries (rounded to 16 digits) cannot fix it; the
    refusal says so instead of naming a wrong kind."""
    base = make_camera("two-slit", seed=3, world=False)
    T = similarity(np.random.default_rng(1), 1e7, 1e-4 / 2)
    with pytest.raises(NotAdmissibleError, match="cannot be classified: rounding its entries to 16 digits"):
        base.transformed(T)


def test_well_conditioned_cameras_do_not_warn(kind):
    with warnings.catch_warnings():
        warnings.simplefilter("error", IllConditionedWarning)
        for seed in range(5):
            cam = make_camera(kind, seed)
            assert cam.classification.condition < 100


def test_cli_shows_the_warning_as_one_line(capsys):
    """`lincam classify` of a near-degenerate map: its kind on stdout, the warning as one line on stderr."""
    import warnings

    from renderer.cli import main

    A = nearly_parallel_slits(3e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("always", IllConditionedWarning)
        assert main(["classify", *map(repr, A.ravel().tolist())]) == 0
    out, err = capsys.readouterr()
    assert "two-slit" in out
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("lincam: warning: ") and "condition number" in lines[0], err

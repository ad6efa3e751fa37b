"""Planned stereo viewpoints keep their rays in free space (issue 26): freespace.py and its use in datasets."""

import json

import mitsuba as mi
import numpy as np
import pytest

import cameras
import renderer
from renderer.products.stereo.freespace import (
    MAX_BAD_FRACTION,
    cameras_in_free_space,
    free_space,
    opposite_sides,
    shrunk,
)
from renderer.products.stereo.rectified import rectification_of

W, H = 64, 48


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def _rect(to_world, two_sided=False, grey=0.5):
    # distinct materials: Mitsuba merges shapes of one material into a mesh whose bounding box it reports invalid
    bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [grey] * 3}}
    return {"type": "rectangle", "to_world": to_world,
            "bsdf": {"type": "twosided", "bsdf": bsdf} if two_sided else bsdf}


def _scene(strip=True, two_sided=False):
    """A backdrop at z = -5 facing +z (20 x 20) and, with ``strip``, a strip x in [1.5, 2.5], y in [-2, 2] at z = -1
    facing away from +z (-z): a camera at z = 0 looking down -z sees the strip's back face."""
    T = mi.ScalarTransform4f
    d = {"type": "scene", "backdrop": _rect(T().translate([0, 0, -5.0]).scale([10.0, 10.0, 1.0]))}
    if strip:
        d["strip"] = _rect(T().translate([2.0, 0, -1.0]).rotate([0, 1, 0], 180).scale([0.5, 2.0, 1.0]), two_sided, 0.3)
    return mi.load_dict(d)


def _ortho(width_units, x=0.0, z=0.0):
    """An orthographic camera looking down -z, its retina ``width_units`` wide centred at (x, 0, z)."""
    retina = cameras.look_at_retina([x, 0, z], [x, 0, z - 1.0], [0, 1, 0], width_units, W, H)
    return cameras.orthographic([0, 0, -1.0], retina=retina, width=W, height=H)


def _centre(c):
    return c.retina_origin + 0.5 * W * c.ex + 0.5 * H * c.ey


def _moved(cam, t):
    T = np.eye(4)
    T[:3, 3] = t
    return cam.transformed(T)


def test_rays_hitting_a_back_face_are_counted_and_in_front_are_not():
    sc = _scene()
    wide = free_space(sc, _ortho(4.0), grid=(64, 48))
    # the retina spans x in [-2, 2): the columns with x in [1.5, 2) (8 of 64) meet the strip from behind
    assert wide.back == 8 * 48 and wide.bad == 8 * 48 and wide.near == 0
    assert wide.fraction == pytest.approx(8 / 64)
    narrow = free_space(sc, _ortho(2.8), grid=(64, 48))  # x in [-1.4, 1.4): the backdrop only, from the front
    assert narrow.bad == 0 and narrow.back == 0


def test_two_sided_back_faces_are_not_bad_and_near_hits_are():
    two = free_space(_scene(two_sided=True), _ortho(4.0), grid=(64, 48))
    assert two.back == 0 and two.back_twosided == 8 * 48 and two.bad == 0
    # a retina 1e-4 in front of the backdrop: every ray hits at once (near distance 1e-3 of the diagonal ~ 0.03)
    sc = _scene(strip=False)
    near = free_space(sc, _ortho(2.0, z=-5.0 + 1e-4), grid=(16, 12))
    assert near.near == near.rays == near.bad == 16 * 12


def test_a_retina_behind_a_surface_is_hidden_from_the_reference_point():
    sc = _scene()
    # the retina behind the strip (z = -1.5), looking away from it: its rays meet the backdrop from the front,
    # but from the reference point (0, 0, 1) its points with x in [1.5, 2.5] lie behind the strip
    cam = _ortho(2.0, x=2.0, z=-1.5)
    assert free_space(sc, cam, grid=(16, 12)).bad == 0
    fs = free_space(sc, cam, reference=[2.0, 0.0, 1.0], grid=(16, 12))
    # the segment from (2, 0, 1) to the retina point (x, y, -1.5) crosses z = -1 at 2 + 0.8 (x - 2): inside the
    # strip for |x - 2| <= 0.625, i.e. grid columns at pixels in [12, 52] of 64: 10 of the 16 (0.5, 4.7, ..., 63.5)
    assert fs.hidden == 10 * 12 and fs.bad == fs.hidden


def test_opposite_sides_counts_points_seen_through_a_wall():
    sc = mi.load_dict({"type": "scene", "wall": _rect(mi.ScalarTransform4f().scale([2.0, 2.0, 1.0]))})
    front = cameras.look_at("pinhole", [0.0, 0.0, 3.0], [0, 0, 0], fov=40, width=W, height=H)
    back = cameras.look_at("pinhole", [0.3, 0.0, -3.0], [0.3, 0, 0], fov=40, width=W, height=H)
    same = cameras.look_at("pinhole", [0.3, 0.0, 3.0], [0.3, 0, 0], fov=40, width=W, height=H)
    opp, seen = opposite_sides(sc, front, back, grid=(32, 24))
    assert seen > 0.3 * 32 * 24 and opp == seen
    opp, seen = opposite_sides(sc, front, same, grid=(32, 24))
    assert seen > 0.3 * 32 * 24 and opp == 0


def test_redraws_stop_at_the_first_pair_in_free_space():
    sc = _scene()
    bad = (_ortho(4.0), _moved(_ortho(4.0), [0.1, 0, 0]), np.eye(4))
    good = (_ortho(2.0), _moved(_ortho(2.0), [0.1, 0, 0]), np.eye(4))
    asked = []

    def redraw(k):
        asked.append(k)
        if k == 1:  # a draw with no pair of this kind: skipped
            raise renderer.RendererError("no rectified view here")
        return good if k == 3 else bad

    out, info = cameras_in_free_space(sc, bad, redraw, tries=5)
    assert out is good and asked == [1, 2, 3]
    assert info["redraws"] == 3 and info["retina_scale"] == 1.0 and info["in_free_space"]
    assert info["first_bad_fraction"] > 0.1 and info["view0"]["bad_fraction"] == 0
    # already in free space: no redraw asked
    asked.clear()
    out, info = cameras_in_free_space(sc, good, redraw)
    assert out is good and asked == [] and info["redraws"] == 0


def test_no_redraw_passes_then_the_retinas_shrink_about_their_centres():
    sc = _scene()
    bad = (_ortho(4.0), _moved(_ortho(4.0), [0.1, 0, 0]), np.eye(4))
    worse = (_ortho(4.4), _moved(_ortho(4.4), [0.1, 0, 0]), np.eye(4))
    out, info = cameras_in_free_space(sc, bad, lambda k: worse, tries=2, shrink=())
    assert out is bad and not info["in_free_space"] and info["redraws"] == 0  # the best draw is kept
    out, info = cameras_in_free_space(sc, bad, lambda k: worse, tries=2)
    # view 1's last pixel centre is at x = 0.1 + 1.4 (63.5 / 32 - 1) s: 1.675 for s = 0.8 (on the strip, which
    # starts at 1.5), 1.478 for s = 0.7 (short of it)
    assert info["in_free_space"] and info["retina_scale"] == pytest.approx(0.7)
    for a, b in zip(out[:2], bad[:2]):
        np.testing.assert_allclose(a.map, b.map, rtol=0, atol=0)
        np.testing.assert_allclose(_centre(a), _centre(b), atol=1e-12)
        np.testing.assert_allclose(a.ex, 0.7 * b.ex, atol=1e-15)
        assert (a.width, a.height) == (W, H)
    assert free_space(sc, out[1], grid=(64, 48)).bad == 0


def test_a_shrunk_rectified_pair_stays_rectified():
    sc = _scene()
    # a nearly orthographic pinhole 20 units behind a 4-wide retina at z = 0, view 1 moved 0.2 along its rows
    retina = cameras.look_at_retina([0, 0, 0.0], [0, 0, -1.0], [0, 1, 0], 4.0, W, H)
    cam0 = cameras.pinhole([0, 0, 20.0], retina=retina, width=W, height=H)
    cam1 = _moved(cam0, [0.2, 0, 0])
    cams = (cam0, cam1, np.eye(4), rectification_of(cam0, cam1))
    out, info = cameras_in_free_space(sc, cams, lambda k: cams, tries=1)
    assert info["in_free_space"] and info["retina_scale"] < 1
    rp = out[3]
    assert rp.cam0 is out[0] and rp.cam1 is out[1]
    # rows still shared: a point's row is the same in both views (reference: the rectified pair's definition)
    X = np.random.default_rng(0).uniform([-1, -1, -4.5], [1, 1, -2], (500, 3))
    p0, p1 = out[0].project(X), out[1].project(X)
    assert np.abs(p0[:, 1] - p1[:, 1]).max() < 1e-9
    # the shift in the smaller pixels: the baseline 0.2 over the new pixel width
    assert rp.shift == pytest.approx(0.2 / np.linalg.norm(out[0].ex), rel=1e-12)


def test_shrunk_refuses_a_bad_factor():
    with pytest.raises(ValueError, match="factor"):
        shrunk(_ortho(2.0), 1.5)


@pytest.mark.slow
def test_street_pushbroom_dataset_retinas_stay_above_the_ground(tmp_path):
    from renderer.products.stereo import dataset as stereo

    out = tmp_path / "d"
    stereo.generate(out, pairs=2, kind_pairs=[("pushbroom", "pushbroom")], scene_names=["street"], width=32,
                    height=24, spp=1, seed=1, stream=open("/dev/null", "w"))  # noqa: SIM115
    man = json.loads((out / "dataset.json").read_text())

    def below_ground(cam):  # the share of the pixel centres' retina points under the street's ground (y = -1)
        jj, ii = np.meshgrid(np.arange(cam.height) + 0.5, np.arange(cam.width) + 0.5, indexing="ij")
        return float(np.mean(cam.retina_points(np.stack([ii.ravel(), jj.ravel()], 1))[:, 1] < -1.0))

    for i, e in enumerate(man["pairs"]):
        assert e["free_space"]["in_free_space"] and e["free_space"]["view0"]["bad_fraction"] <= MAX_BAD_FRACTION
        # the first draw (what lincam made before: an 8 x 6 retina centred 1.2 above the ground) reaches below it
        first = stereo.pair_cameras("street", ("pushbroom", "pushbroom"), 32, 24, np.random.default_rng([1, i]))
        assert max(below_ground(c) for c in first[:2]) > 0.05
        for v in (0, 1):
            assert below_ground(cameras.load_camera(out / e["id"] / f"cam{v}.json")) <= 0.005


def test_an_extra_score_is_sought_like_free_space_and_reported_apart():
    # good is in free space, bad is not; the extra requirement fails good (score 2) and passes "other" (0.5)
    sc = _scene()
    bad = (_ortho(4.0), _moved(_ortho(4.0), [0.1, 0, 0]), np.eye(4))
    good = (_ortho(2.0), _moved(_ortho(2.0), [0.1, 0, 0]), np.eye(4))
    other = (_ortho(2.0), _moved(_ortho(2.0), [0.2, 0, 0]), np.eye(4))
    scores = {id(good): 2.0, id(other): 0.5, id(bad): 0.5}
    out, info = cameras_in_free_space(sc, good, lambda k: other if k == 2 else bad, tries=4, shrink=(),
                                      extra_score=lambda d: scores[id(d)])
    assert out is other and info["redraws"] == 2 and info["in_free_space"]
    assert info["extra_score"] == 0.5 and info["extra_passed"] is True
    # nothing passes the extra requirement: the draw in free space with the lowest score is kept, and says so
    out, info = cameras_in_free_space(sc, good, lambda k: bad, tries=2, shrink=(), extra_score=lambda d: 2.0)
    assert out is good and info["in_free_space"] and info["extra_passed"] is False and info["extra_score"] == 2.0
    # free space comes first: a draw out of it never wins on its extra score (bad scores 0.5, good 5)
    out, info = cameras_in_free_space(sc, bad, lambda k: good, tries=1, shrink=(),
                                      extra_score=lambda d: 5.0 if d is good else 0.5)
    assert out is good and info["in_free_space"] and info["extra_score"] == 5.0 and not info["extra_passed"]
    # without it, the summary has no such keys
    _, info = cameras_in_free_space(sc, good, lambda k: bad, tries=2)
    assert "extra_score" not in info

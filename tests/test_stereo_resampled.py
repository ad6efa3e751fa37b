"""Oblique pairs of ``lincam stereo --rectified``, rectified by resampling: rows, disparities, depth, files."""

from __future__ import annotations

import json

import mitsuba as mi
import numpy as np
import pytest

import renderer
from renderer.pipeline.imageio import read_pfm
from renderer.products.stereo import dataset as stereo
from renderer.products.stereo.truth import VISIBLE

W, H = 64, 48


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


@pytest.fixture(scope="module")
def oblique(tmp_path_factory):
    out = tmp_path_factory.mktemp("st") / "obl"
    stereo.generate(out, pairs=2, rectified=True, kinds=["oblique"], scene_names=["checker-room", "street"], width=W,
                    height=H, spp=4, seed=5, rays=True, stream=open("/dev/null", "w"))  # noqa: SIM115
    return out


def _pairs(ds):
    return stereo.load(ds).pairs


def test_files_and_manifest(oblique):
    man = json.loads((oblique / "dataset.json").read_text())
    assert man["version"] == stereo.FORMAT_VERSION == 5
    for p in _pairs(oblique):
        for f in ("disp0.pfm", "disp1.pfm", "calib.txt", "rectification.json", "resample.npz", "rays0.npz"):
            assert (p.path / f).is_file(), f
        assert not (p.path / "rows.npz").exists()  # the per-row linear model does not apply
        r = p.info["rectification"]
        assert r["family"] == "quadrics" and r["resampled"] is True and r["linear"] is False
        assert p.info["kinds"] == ["oblique", "oblique"] and p.cameras[0].type == "oblique"
        rj = json.loads((p.path / "rectification.json").read_text())
        assert rj["resampled"] and rj["oversample"] == 2 and "quadrics" in rj
        cal = dict(line.split("=", 1) for line in (p.path / "calib.txt").read_text().splitlines())
        assert "cam0" not in cal and "doffs" not in cal and int(cal["width"]) == W and int(cal["height"]) == H
        assert float(cal["vmin"]) <= float(cal["vmax"])


def test_corresponding_points_share_their_row_and_disparity_is_exact(oblique):
    """The issue's measures: |y0 - y1| <= 1e-4 px at every visible pixel, ``x0 - disp0 = corr0.x`` to 1e-4 px
    (both views), and the manifest's own record of the row gap agrees."""
    y = np.broadcast_to((np.arange(H) + 0.5)[:, None], (H, W))
    x = np.broadcast_to(np.arange(W) + 0.5, (H, W))
    for p in _pairs(oblique):
        seen = 0
        for v in (0, 1):
            gt = p.truth(v)
            vis = gt["status"] == VISIBLE
            seen += int(vis.sum())
            assert np.abs(gt["corr"][..., 1] - y)[vis].max() <= 1e-4
            d = read_pfm(p.path / f"disp{v}.pfm")
            est = x - d if v == 0 else x + d
            assert np.abs(est - gt["corr"][..., 0])[vis].max() <= 1e-4
            hit = np.isfinite(gt["depth"])
            np.testing.assert_array_equal(np.isfinite(d), hit & np.isfinite(d))  # no disparity without a hit
            assert np.isfinite(d[vis]).all()
        assert seen > 0.3 * 2 * W * H, seen  # most of both views is seen by the other (not a degenerate pair)
        assert p.info["rectification"]["rows_max_px"] <= 1e-6


def test_disparity_to_depth_matches_the_cast_depth(oblique):
    """``Pair.quadric_rectification.depth_from_disparity`` against the ray-cast depth (``gt0.exr``) at every visible
    pixel: the point at the cast depth on the pixel's ray, its disparity from view 1's rectified coordinates, the
    depth back from the rectification alone: 1e-6 relative; the stored float32 disparity is that disparity to
    1e-4 px, and from the file itself the depth is still within 1e-4 relative (float32 rounding of d near the
    plane, where the depth is most sensitive to it)."""
    jj, ii = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    for p in _pairs(oblique):
        rect = p.quadric_rectification
        assert rect is not None and (rect.width, rect.height) == (W, H)
        gt = p.truth(0)
        vis = gt["status"] == VISIBLE
        px = np.stack([ii[vis], jj[vis]], axis=1)
        o, dirs = rect.rays(0, px)
        X = o + gt["depth"][vis][:, None] * dirs
        d = px[:, 0] - rect.rectified_coordinates(1, X)[:, 0]
        np.testing.assert_allclose(rect.depth_from_disparity(px, d), gt["depth"][vis], rtol=1e-6)
        disp = read_pfm(p.path / "disp0.pfm").astype(np.float64)
        assert np.abs(disp[vis] - d).max() <= 1e-4
        np.testing.assert_allclose(rect.depth_from_disparity(px, disp[vis]), gt["depth"][vis], rtol=1e-4)


def test_masks_match_the_status_and_a_linear_pair_has_no_quadric_rectification(oblique, tmp_path):
    from renderer.pipeline.imageio import read_pixels

    for p in _pairs(oblique):
        for v in (0, 1):
            m = read_pixels(p.path / f"mask{v}nocc.png", "uint8")[0][..., 0]
            st = p.truth(v)["status"]
            assert set(np.unique(m)) <= {0, 128, 255}
            np.testing.assert_array_equal(m == 255, st == VISIBLE)
            np.testing.assert_array_equal(m == 0, ~np.isfinite(p.truth(v)["depth"]))
    lin = tmp_path / "lin"
    stereo.generate(lin, pairs=1, rectified=True, kinds=["pencil"], scene_names=["street"], width=16, height=12,
                    spp=1, seed=0, stream=open("/dev/null", "w"))  # noqa: SIM115
    assert stereo.load(lin).pairs[0].quadric_rectification is None


def test_the_resampled_images_agree_at_true_matches(oblique):
    """The rendered, resampled views show the same surface at corresponding pixels: on 5x5-box-filtered grey
    images (the 4-spp noise averaged), the difference at the true match is well below the one 8 px off along the
    row (a wrong rectification or resampling shows here; measured at 80x60, 8 spp: 0.007 vs 0.020 on the
    checker room, 0.012 vs 0.061 on the street)."""
    from scipy.ndimage import map_coordinates, uniform_filter

    for p in _pairs(oblique):
        a_img, b_img = (uniform_filter(p.view(v)["rgb"].mean(axis=2), 5) for v in (0, 1))
        gt = p.truth(0)
        vis = gt["status"] == VISIBLE
        jj, ii = np.nonzero(vis)
        c = gt["corr"][vis]
        a = a_img[jj, ii]

        good, off = (np.mean(np.abs(a - map_coordinates(b_img, [c[:, 1] - 0.5, c[:, 0] - 0.5 + shift], order=1,
                                                        mode="nearest"))) for shift in (0, 8))
        assert good < 0.6 * off, (p.info["scene"], good, off)


def test_stereo_dataset_items_and_rays(oblique):
    ds = stereo.StereoDataset(oblique)
    it = ds[0]
    assert it["kind0"] == it["kind1"] == "oblique"
    assert it["disp0"].shape == (H, W) and it["image0"].shape == (H, W, 3)
    p = _pairs(oblique)[0]
    rays = np.load(p.path / "rays0.npz")
    rect = p.quadric_rectification
    o, d = rect.rays(0, np.array([[10.5, 20.5]]))
    np.testing.assert_allclose(rays["origins"][20, 10], o[0], atol=1e-12)
    np.testing.assert_allclose(rays["directions"][20, 10], d[0], atol=1e-12)
    src = np.load(p.path / "resample.npz")["source0"]
    np.testing.assert_allclose(src[20, 10], rect.source_pixels(0, np.array([[10.5, 20.5]]))[0], atol=1e-9)


def test_epipolar_json_is_for_the_cameras_and_matches_carry_their_pixels(oblique):
    from cameras.epipolar import algebraic_residuals, fundamental_matrix

    p = _pairs(oblique)[0]
    m = p.matches
    c0, c1 = p.cameras
    np.testing.assert_allclose(m["cam_px0"], c0.project(m["points"]), atol=1e-9)
    F = fundamental_matrix(c0, c1)
    assert algebraic_residuals(F, m["cam_px0"], m["cam_px1"]).max() < 1e-9
    assert p.epipolar["residuals"]["F_algebraic_max"] < 1e-9
    # the rectified matches share their row
    assert np.abs(m["px0"][:, 1] - m["px1"][:, 1]).max() < 1e-6


def test_a_version_4_dataset_is_extended(tmp_path):
    """Version 5 only added resampled pairs: a version 4 dataset is extended (older ones are not)."""
    out = tmp_path / "v4"
    stereo.generate(out, pairs=1, kinds=["pinhole"], scene_names=["street"], width=16, height=12, spp=1, seed=0,
                    stream=open("/dev/null", "w"))  # noqa: SIM115
    man = json.loads((out / "dataset.json").read_text())
    man["version"] = 4
    (out / "dataset.json").write_text(json.dumps(man))
    stereo.generate(out, pairs=2, kinds=["pinhole"], scene_names=["street"], width=16, height=12, spp=1, seed=0,
                    stream=open("/dev/null", "w"))  # noqa: SIM115
    assert len(stereo.load(out).pairs) == 2


def test_a_version_4_dataset_of_mixed_rectified_pairs_is_not_extended(tmp_path):
    """Version 5 plans mixed rectified pairs anew (pencil twist, nearer slits): resuming a version 4 dataset of them
    would plan its next pairs another way than its first, so it is refused in one line, and nothing is written."""
    from renderer.errors import RendererError

    out = tmp_path / "v4mixed"
    kw = dict(rectified=True, kind_pairs=[("pinhole", "pencil")], scene_names=["street"], width=16, height=12, spp=1,
              seed=0, stream=open("/dev/null", "w"))  # noqa: SIM115
    stereo.generate(out, pairs=1, **kw)
    man = json.loads((out / "dataset.json").read_text())
    man["version"] = 4
    (out / "dataset.json").write_text(json.dumps(man))
    with pytest.raises(RendererError, match="version 4 with mixed rectified pairs"):
        stereo.generate(out, pairs=2, **kw)
    assert sorted(p.name for p in out.glob("pair_*")) == ["pair_0000"]


def test_quadric_rectification_round_trips_through_its_dict(oblique):
    from cameras.epipolar import QuadricRectification
    from cameras.errors import CameraError

    p = _pairs(oblique)[1]
    rect = p.quadric_rectification
    again = QuadricRectification.from_dict(json.loads(json.dumps(rect.to_dict())), *p.cameras)
    X = p.truth(0)["points"][H // 2, :: 8]
    X = X[np.isfinite(X).all(1)]
    np.testing.assert_allclose(again.rectified_coordinates(1, X), rect.rectified_coordinates(1, X), atol=1e-12)
    assert again.plane_depth == pytest.approx(p.info["rectification"]["plane_depth"], rel=1e-12)
    bad = rect.to_dict()
    del bad["A"]
    with pytest.raises(CameraError, match="not a QuadricRectification"):
        QuadricRectification.from_dict(bad, *p.cameras)


@pytest.mark.parametrize("pair", [("oblique", "pinhole"), ("two-slit", "oblique")])
def test_mixed_oblique_pairs_are_refused_before_writing(tmp_path, pair):
    with pytest.raises(renderer.RendererError, match=f"{'/'.join(pair)} cannot be rectified: an oblique camera"):
        stereo.generate(tmp_path / "x", pairs=1, width=8, height=6, spp=1, rectified=True, kind_pairs=[pair])
    assert not (tmp_path / "x").exists()


def test_the_cast_ground_truth_agrees_with_an_independent_cast(oblique):
    """The stored hit points of view 0 are where the rectified pixels' rays (``rect.rays``, rebuilt from the
    files) first meet the scene (Mitsuba's intersection, cast here again)."""
    p = _pairs(oblique)[0]
    rect = p.quadric_rectification
    source = renderer.pipeline.scene.resolve_scene(p.info["scene"])
    sc, _ = source.load(p.cameras[0], spp=1)
    jj, ii = np.meshgrid(np.arange(0, H, 5) + 0.5, np.arange(0, W, 7) + 0.5, indexing="ij")
    px = np.stack([ii.ravel(), jj.ravel()], axis=1)
    o, d = rect.rays(0, px)
    ray = mi.Ray3f(mi.Point3f(*[mi.Float(o[:, k].astype(np.float32)) for k in range(3)]),
                   mi.Vector3f(*[mi.Float(d[:, k].astype(np.float32)) for k in range(3)]))
    si = sc.ray_intersect(ray)
    X = np.array(si.p, dtype=np.float64).reshape(3, -1).T
    ok = np.array(si.is_valid(), dtype=bool)
    pts = p.truth(0)["points"][jj.ravel().astype(int), ii.ravel().astype(int)]
    assert ok.sum() > 0.8 * len(px)
    err = np.linalg.norm(X[ok] - pts[ok], axis=1) / np.linalg.norm(X[ok] - o[ok], axis=1)
    assert np.median(err) < 1e-5 and err.max() < 1e-3


def test_a_baseline_gives_the_disparity_range_of_a_pinhole_pair():
    """``fitted_to_scene`` gives the oblique pair the disparity range of the rectified pinhole pair of the same
    baseline at the same view: measured on a scene of two walls (3 and 6 units from the retina, the nearer one
    covering the left half of the view) through the pair's own rectification, against the pinhole disparities
    ``f b / z`` computed here from the field of view (the pinhole's centre 1 unit behind its retina)."""
    import cameras
    from renderer.products.stereo.resampled import ObliquePlan, fitted_to_scene, oblique_draw

    def wall(z, x0, x1, half=20.0):  # a rectangle facing the camera at depth z, over x0..x1
        sx, cx = 0.5 * (x1 - x0), 0.5 * (x1 + x0)
        return {"type": "rectangle", "to_world": mi.ScalarTransform4f().translate([cx, 0, z]).scale([sx, half, 1])
                .rotate([0, 1, 0], 180)}

    scene_obj = mi.load_dict({"type": "scene", "near": wall(3.0, -20.0, 0.0), "far": wall(6.0, -20.0, 20.0)})
    Wd, Hd, fov, b = 320, 240, 40.0, 0.4
    eye, target = [0.0, 0.0, 0.0], [0.0, 0.0, 4.5]
    ortho = cameras.look_at("orthographic", eye, target, (0, 1, 0), fov=fov, width=Wd, height=Hd)
    pin = cameras.look_at("pinhole", eye, target, (0, 1, 0), fov=fov, width=Wd, height=Hd)
    draw = fitted_to_scene(scene_obj, oblique_draw(ObliquePlan(ortho, 0.05, near=2.0, plane=9.0, pinhole=pin,
                                                               baseline=b)))
    rect, plan = draw[3], draw[4]
    assert plan.near == pytest.approx(3.0, rel=0.02) and plan.plane == pytest.approx(1.05 * 6.0, rel=0.02)
    f_px = 0.5 * Wd / np.tan(np.radians(0.5 * fov))
    want = f_px * b * (1 / (3.0 + 1) - 1 / (6.0 + 1))  # pixels: the pinhole pair's range from 3 to 6 units
    o, d = rect.rays(0, np.array([[0.5 * Wd, 0.5 * Hd]]))
    X = o[0] + np.array([3.0, 6.0])[:, None] * d[0]
    disp = rect.rectified_coordinates(0, X)[:, 0] - rect.rectified_coordinates(1, X)[:, 0]
    got = disp[0] - disp[1]
    # the oblique pair's disparity is linear in depth and zero on Pi (1.05 x 6 units): 3 of its 3.3 units of
    # range lie between the walls; the twist's tilt is a few degrees
    assert 0.88 * want < got < 1.0 * want, (got, want)  # 0.94 when written

"""Rectified stereo datasets beyond pinholes (issue 26): same-side visibility, disparities, masks, calibration."""

import mitsuba as mi
import numpy as np
import pytest

import cameras
import renderer
from renderer.plugins import sensor_dict
from renderer.products.stereo.truth import OCCLUDED, VISIBLE, dense_ground_truth

W, H = 64, 48


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def _wall_scene(cam):
    """One thin wall: a 4 x 4 rectangle in the plane z = 0 (normal +z), nothing else."""
    return mi.load_dict({"type": "scene", "sensor": sensor_dict(cam, spp=1),
                         "wall": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale([2.0, 2.0, 1.0])}})


@pytest.mark.parametrize("kind", ["pinhole", "two-slit"])
def test_a_wall_seen_from_its_two_sides_is_not_visible_in_both(kind):
    # view 0 in front of the wall, view 1 behind it: both see the same wall points, from opposite sides; the
    # occlusion test alone (view 1's ray hits X first) called them visible
    front = cameras.look_at(kind, [0.0, 0.0, 3.0], [0, 0, 0], fov=40, width=W, height=H)
    back = cameras.look_at(kind, [0.3, 0.0, -3.0], [0.3, 0, 0], fov=40, width=W, height=H)
    same_side = cameras.look_at(kind, [0.3, 0.0, 3.0], [0.3, 0, 0], fov=40, width=W, height=H)
    sc = _wall_scene(front)
    across = dense_ground_truth(sc, front, back)
    hits = np.isfinite(across["depth"])
    assert hits.sum() > 0.5 * W * H  # the wall fills most of view 0
    assert np.count_nonzero(across["status"] == VISIBLE) == 0
    assert np.count_nonzero(across["status"][hits] == OCCLUDED) > 0.3 * W * H
    assert np.all(np.isnan(across["corr"][across["status"] != VISIBLE]))
    # the control: a view on the same side sees those points, and they stay visible
    control = dense_ground_truth(sc, front, same_side)
    assert np.count_nonzero(control["status"] == VISIBLE) > 0.3 * W * H


# ------------------------------------------------------------------------------------------- rectified datasets
KIND_PAIRS = [("two-slit", "two-slit"), ("pushbroom", "pushbroom"), ("pencil", "pencil"), ("pinhole", "pinhole")]


@pytest.fixture(scope="module")
def rect(tmp_path_factory):
    from renderer.products.stereo import dataset as stereo

    out = tmp_path_factory.mktemp("st") / "rect"
    stereo.generate(out, pairs=4, rectified=True, kind_pairs=KIND_PAIRS, scene_names=["checker-room", "cornell-box"],
                    width=W, height=H, spp=1, seed=5, stream=open("/dev/null", "w"))  # noqa: SIM115
    return out


def _depth_from_rows(rows, x, y, d, view):
    """The formula of docs/stereo-format.md ("Rectified pairs beyond pinholes"), written out from rows.npz alone."""
    j = np.floor(y).astype(int)
    f, s0 = rows["f"][j], rows["s0"][j]
    h, B, doffs, shift = (float(rows[k]) for k in ("pixel_size", "baseline", "doffs", "shift"))
    tau = f * B / (d + doffs) - f * h
    g = (x * h - s0) / (f * h) if view == 0 else ((x + shift) * h - (s0 + B)) / (f * h)
    return tau * np.sqrt(1 + g * g)


def test_rectified_pairs_of_every_family_have_middlebury_ground_truth(rect):
    import json

    from renderer.pipeline.imageio import read_pfm, read_pixels
    from renderer.products.stereo import dataset as stereo

    ds = stereo.load(rect)
    assert [tuple(p.info["kinds"]) for p in ds.pairs] == KIND_PAIRS
    for pr in ds.pairs:
        info = pr.info["rectification"]
        assert info["family"] == "planes" and info["linear"] is True and info["resampled"] is False
        assert json.loads((pr.path / "rectification.json").read_text())["case"] == info["case"]
        rows = dict(np.load(pr.path / "rows.npz"))
        cams = pr.cameras
        for v in (0, 1):
            gt = pr.truth(v)
            disp = read_pfm(pr.path / f"disp{v}.pfm")
            h_, w_ = disp.shape
            assert (w_, h_) == (cams[v].width, cams[v].height)
            y, x = np.meshgrid(np.arange(h_) + 0.5, np.arange(w_) + 0.5, indexing="ij")
            vis = gt["status"] == VISIBLE
            assert vis.sum() > 0.2 * w_ * h_, pr.info
            # rows agree and x0 - disp0 = corr0.x (x1 + disp1 = corr1.x): the issue's 1e-4 px
            assert np.abs(gt["corr"][..., 1] - y)[vis].max() <= 1e-4
            xo = x - disp if v == 0 else x + disp
            assert np.abs(xo - gt["corr"][..., 0])[vis].max() <= 1e-4
            hit = np.isfinite(gt["depth"])
            assert np.all(np.isinf(disp[~hit])) and np.all(np.isfinite(disp[hit]))
            # the formula against the ray-cast depth: the point at the cast depth on the pixel's ray, its disparity
            # from the other view's projection, the depth back from rows.npz alone (1e-6 relative; measured 1e-13)
            o, dirs = cams[v].rays(np.stack([x[hit], y[hit]], 1))
            X = o + gt["depth"][hit][:, None] * dirs
            u = cams[1 - v].project(X)[:, 0]
            d = x[hit] - u if v == 0 else u - x[hit]
            back = _depth_from_rows(rows, x[hit], y[hit], d, v)
            np.testing.assert_allclose(back, gt["depth"][hit], rtol=1e-6)
            # the stored float32 disparity is that disparity to 1e-4 px (float32 hit points: ~1e-5 px measured)
            assert np.abs(disp[hit] - d).max() <= 1e-4
            # MiddEval3 masks: 0 no hit, 128 occluded / outside, 255 visible
            m = read_pixels(pr.path / f"mask{v}nocc.png", "uint8")[0][..., 0]
            assert set(np.unique(m)) <= {0, 128, 255}
            np.testing.assert_array_equal(m == 255, vis)
            np.testing.assert_array_equal(m == 0, ~hit)
        cal = dict(line.split("=", 1) for line in (pr.path / "calib.txt").read_text().splitlines())
        assert float(cal["baseline"]) == pytest.approx(float(rows["baseline"]), rel=1e-9)
        assert abs(float(cal["doffs"])) < 1e-6 and int(cal["width"]) == cams[0].width
        assert ("cam0" in cal) == (pr.info["kinds"][0] == "pinhole")


@pytest.mark.parametrize("kw, msg", [
    ({"kind_pairs": [("oblique", "two-slit")]}, "oblique/two-slit cannot be rectified: an oblique camera"),
    ({"kinds": ["orthographic"]}, "same rays"),
    ({"kinds": ["pinhole", "oblique"]}, "pinhole/oblique cannot be rectified"),
    ({"kind_pairs": [("two-slit", "orthographic")]}, "two-slit/orthographic cannot be rectified"),
    ({"kind_pairs": [("pinhole", "pushbroom")]}, "pinhole/pushbroom is not made: in each epipolar plane"),
    ({"kind_pairs": [("pushbroom", "pencil")]}, "pushbroom/pencil is not made"),
    ({"kinds": ["two-slit", "pushbroom"]}, "two-slit/pushbroom is not made"),
])
def test_incompatible_kind_pairs_are_refused_before_writing(tmp_path, kw, msg):
    from renderer.products.stereo import dataset as stereo

    with pytest.raises(renderer.RendererError, match=msg):
        stereo.generate(tmp_path / "x", pairs=1, width=8, height=6, spp=1, rectified=True, **kw)
    assert not (tmp_path / "x").exists()


def test_cli_refuses_an_incompatible_rectified_pair_in_one_line(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "renderer.cli", "stereo", "--out", str(tmp_path / "x"), "--rectified",
                        "--kinds", "pencil,oblique", "--width", "8", "--height", "6"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "oblique" in r.stderr
    assert not (tmp_path / "x").exists()


def test_cli_refuses_a_mixed_pushbroom_pair_in_one_line(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "renderer.cli", "stereo", "--out", str(tmp_path / "x"), "--rectified",
                        "--kind-pairs", "pushbroom/pinhole", "--width", "8", "--height", "6"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "in proportion to the depth" in r.stderr
    assert not (tmp_path / "x").exists()


def test_cast_normals_are_optional_and_leave_the_default_unchanged():
    from renderer.pipeline.check import cast_pixel_centres

    cam = cameras.look_at("pinhole", [0.0, 0.0, 3.0], [0, 0, 0], fov=40, width=16, height=12)
    sc = _wall_scene(cam)
    c, p, v = cast_pixel_centres(sc, cam)
    c2, p2, v2, n, d = cast_pixel_centres(sc, cam, normals=True)
    np.testing.assert_array_equal(p[v], p2[v2])
    np.testing.assert_allclose(np.abs(n[v][:, 2]), 1, atol=1e-6)  # the wall's normal is +-z
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, atol=1e-6)
    assert np.all(d[:, 2] < 0)  # looking down -z at the wall


def test_masks_are_invalid_near_the_in_row_epipoles_of_a_mixed_pair():
    # a pinhole and a two-slit camera whose slit passes through the centre (benchmarks/bench_rectify_families.py):
    # each row has an epipole, where depth is undetermined; the masks drop the pixels within EPIPOLE_MARGIN of it
    from cameras.epipolar import rectify
    from renderer.products.stereo import rectified as rect_mod

    ret = cameras.look_at_retina([0, 0, 0], [0, 0, 1], [0, 1, 0], 2.0, W, H)
    ret1 = cameras.look_at_retina([-0.3, 0, 0], [-0.3, 0, 1], [0, 1, 0], 2.0, W, H)
    c0 = cameras.pinhole([0, 0, -1.0], retina=ret, width=W, height=H)
    c1 = cameras.two_slit(([-0.3, 0, -1.0], [1.0, 0, 0]), ([-0.3, 0, -2.5], [0, 1.0, 0]), retina=ret1, width=W,
                          height=H)
    rp = rectify(c0, c1)
    near = rect_mod._near_epipole(rp, 0)
    assert near is not None and near.any()
    e = rp.row_epipoles(np.arange(rp.height) + 0.5)[:, 0]
    x = np.arange(rp.width) + 0.5
    np.testing.assert_array_equal(near, np.abs(x[None, :] - e[:, None]) < rect_mod.EPIPOLE_MARGIN)
    status = np.full((rp.height, rp.width), VISIBLE, dtype=np.uint8)
    m = rect_mod.middlebury_mask(status, near)
    assert np.all(m[near] == rect_mod.MASK_INVALID) and np.all(m[~near] == rect_mod.MASK_VISIBLE)


# ------------------------------------------------------------------------------------------------ mixed pairs
MIXED = [("pinhole", "two-slit"), ("two-slit", "pencil"), ("two-slit", "pinhole"), ("pencil", "pinhole")]


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    from renderer.products.stereo import dataset as stereo

    out = tmp_path_factory.mktemp("st") / "mixed"
    # not the checker-room: seen from near its walls, a two-slit mix's row scale spreads over 1.7 to 3.4 (the
    # forward step of 1.5 units between the in-plane centres against depths of 2 to 8), so no column scale fits
    # the whole view (docs/stereo-format.md, "Mixed pairs a matcher can use")
    stereo.generate(out, pairs=4, rectified=True, kind_pairs=MIXED, scene_names=["street", "cornell-box"],
                    width=W, height=H, spp=1, seed=5, stream=open("/dev/null", "w"))  # noqa: SIM115
    return out


def _general_depth(rows, x, y, d, view):
    """The general row formula of docs/stereo-format.md ("Mixed pairs"), written out from rows.npz alone."""
    j = np.floor(y).astype(int)
    h, shift, k = float(rows["pixel_size"]), float(rows["shift"]), float(rows["scale1"])
    a0, a1 = (x * h, (k * (x - d) + shift) * h) if view == 0 else ((x + d) * h, (k * x + shift) * h)
    (s0, t0, w0), (s1, t1, w1) = rows["Q0"][j].T, rows["Q1"][j].T
    g0, g1 = (a0 * w0 - s0) / -t0, (a1 * w1 - s1) / -t1
    tau = (a0 - a1) / (g1 - g0)
    g = g0 if view == 0 else g1
    return tau * np.sqrt(1 + g * g)


def test_mixed_rectified_pairs_have_rows_and_disparities_to_the_issue_tolerances(mixed):
    import json

    from renderer.pipeline.imageio import read_pfm, read_pixels
    from renderer.products.stereo import dataset as stereo
    from renderer.products.stereo import rectified as rect_mod

    ds = stereo.load(mixed)
    assert [tuple(p.info["kinds"]) for p in ds.pairs] == MIXED
    for pr in ds.pairs:
        info = pr.info["rectification"]
        assert info["family"] == "planes" and info["linear"] is True and info["resampled"] is False
        rj = json.loads((pr.path / "rectification.json").read_text())
        # in-row epipoles, but for a pinhole and a pencil camera: both in-plane centres on the shared line, whose
        # direction is the rows'
        assert rj["kinds"] == pr.info["kinds"] and rj["epipoles_in_rows"] is (set(pr.info["kinds"]) != {"pinhole",
                                                                                                        "pencil"})
        rows = dict(np.load(pr.path / "rows.npz"))
        assert bool(rows["mixed"])
        cams = pr.cameras
        assert [c.type for c in cams] == pr.info["kinds"]
        assert (cams[0].width, cams[0].height) == (W, H)  # mixed pairs are fitted into the asked size
        for v in (0, 1):
            gt = pr.truth(v)
            disp = read_pfm(pr.path / f"disp{v}.pfm")
            y, x = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
            m = read_pixels(pr.path / f"mask{v}nocc.png", "uint8")[0][..., 0]
            vis = gt["status"] == VISIBLE
            assert vis.sum() > 0.1 * W * H, pr.info
            # the issue's tolerances: rows within 1e-4 px, x0 - disp0 = corr0.x (x1 + disp1 = corr1.x) to 1e-4 px
            assert np.abs(gt["corr"][..., 1] - y)[vis].max() <= 1e-4
            xo = x - disp if v == 0 else x + disp
            assert np.abs(xo - gt["corr"][..., 0])[vis].max() <= 1e-4
            # in-row epipoles: the pixels within EPIPOLE_MARGIN px are invalid (depth undetermined there)
            e = _epipoles(rows)[:, v]
            near = np.abs(x - e[:, None]) < 2.0
            assert np.all(m[near] == 0)
            # disparity to depth from rows.npz alone against the ray-cast depth, away from the epipoles (1e-6 rel.)
            use = np.isfinite(gt["depth"]) & ~near
            o, dirs = cams[v].rays(np.stack([x[use], y[use]], 1))
            X = o + gt["depth"][use][:, None] * dirs
            u = cams[1 - v].project(X)[:, 0]
            d = x[use] - u if v == 0 else u - x[use]
            np.testing.assert_allclose(_general_depth(rows, x[use], y[use], d, v), gt["depth"][use], rtol=1e-6)
            np.testing.assert_allclose(rect_mod.depth_from_rows(rows, np.stack([x[use], y[use]], 1), d, v),
                                       gt["depth"][use], rtol=1e-6)  # the library's reader of rows.npz, the same
            # the stored disparity (float32 hit points) against that one (float32 depths): their rounding moves view
            # 1's column 1 / scale1 times as far as view 0's (view 1's pixels are scale1 times as wide)
            assert np.abs(disp[use] - d).max() <= 1e-4 / min(1.0, float(rows["scale1"])), pr.info
        cal = dict(line.split("=", 1) for line in (pr.path / "calib.txt").read_text().splitlines())
        assert "cam0" not in cal and "doffs" not in cal and "mixed kinds" in cal["model"]
        assert float(cal["scale1"]) == pytest.approx(float(rows["scale1"]), rel=1e-9)
        # view 1's columns are matched to view 0's: its image along a row has view 0's size where the scene is, as
        # the ground truth says (d corr0.x / dx between visible neighbours, not the closed form the manifest uses)
        st = pr.truth(0)["status"]
        both = (st[:, 1:] == VISIBLE) & (st[:, :-1] == VISIBLE)
        dx = np.diff(pr.truth(0)["corr"][..., 0], axis=1)[both]
        assert np.median(dx) == pytest.approx(1.0, abs=0.1), pr.info
        assert info["row_scale"]["median"] == pytest.approx(1.0, abs=0.1)
        assert pr.info["free_space"]["extra_passed"] is True  # planned matchable (rectified.match_score <= 1)
        assert info["row_scale"]["p5"] <= info["row_scale"]["median"] <= info["row_scale"]["p95"]
        # positive disparities (smallest 2 px on view 0's probe of the scene): what a matcher searching [0, ndisp)
        # needs; a pixel between the probe's rays may go a little below
        vis0 = pr.truth(0)["status"] == VISIBLE
        assert np.percentile(read_pfm(pr.path / "disp0.pfm")[vis0], 1) >= 0, pr.info


def _epipoles(rows):
    """In-row epipoles (px0, px1) per row from rows.npz: the line Q0 Q1 meets the row t = 0 at s / w."""
    L = np.cross(rows["Q0"], rows["Q1"])
    E = np.cross(L, [0.0, 1.0, 0.0])
    a = E[:, 0] / E[:, 2]
    px0 = a / float(rows["pixel_size"])
    return np.stack([px0, (px0 - float(rows["shift"])) / float(rows["scale1"])], axis=1)


def test_checker_room_mixes_with_a_two_slit_camera_get_nearer_slits_and_become_matchable(tmp_path, monkeypatch):
    """Seen from 2 to 8 units, a two-slit mix's row scale ``Z / (Z - step)`` (step 1.5 units between its slits)
    spreads too far for any column scale: such a pair is planned again with the slits nearer
    (``dataset.MIXED_SLIT_RATIOS``). Measured on the ground truth (d corr0.x / dx between visible neighbours: view
    1's row scale at view 0's pixels, p5 to p95), against the same pairs planned without the fallback."""
    from renderer.products.stereo import dataset as stereo

    kw = dict(pairs=2, rectified=True, kind_pairs=[("two-slit", "pinhole"), ("pencil", "two-slit")],
              scene_names=["checker-room"], width=W, height=H, spp=1, seed=0)

    def spreads(out):
        ds, res = stereo.load(out), []
        for pr in ds.pairs:
            gt = pr.truth(0)
            both = (gt["status"][:, 1:] == VISIBLE) & (gt["status"][:, :-1] == VISIBLE)
            dx = np.diff(gt["corr"][..., 0], axis=1)[both]
            y = np.broadcast_to((np.arange(H) + 0.5)[:, None], (H, W))
            vis = gt["status"] == VISIBLE
            assert np.abs(gt["corr"][..., 1] - y)[vis].max() <= 1e-4  # rows exact whatever the slits
            res.append((pr.info["free_space"], np.percentile(dx, 5), np.percentile(dx, 95)))
        return res

    with monkeypatch.context() as m:
        m.setattr(stereo, "MIXED_SLIT_RATIOS", ())
        stereo.generate(tmp_path / "before", stream=open("/dev/null", "w"), **kw)  # noqa: SIM115
    stereo.generate(tmp_path / "after", stream=open("/dev/null", "w"), **kw)  # noqa: SIM115
    for (fs0, lo0, hi0), (fs1, lo1, hi1) in zip(spreads(tmp_path / "before"), spreads(tmp_path / "after")):
        assert fs0["extra_passed"] is False and "slit_ratio" not in fs0
        assert fs1["extra_passed"] is True and fs1["slit_ratio"] in stereo.MIXED_SLIT_RATIOS
        # the row scale varies less over the view (dx also holds each surface's disparity gradient, as in any
        # stereo pair: 0.17-1.55 before, 0.30-1.35 after for the two-slit/pinhole pair when written)
        assert hi1 / lo1 < 0.8 * hi0 / lo0, (lo0, hi0, lo1, hi1)


@pytest.mark.parametrize("kinds", [("pinhole", "pencil"), ("pencil", "pinhole"), ("two-slit", "pencil")])
def test_a_mixed_pair_with_a_pencil_camera_has_one_baseline_down_the_image(kinds):
    """A pencil's rays of each plane through its axis meet at a point that moves along the axis from row to row;
    with ``plan.mixed_pencil_twist`` the pair's effective baseline stays within a quarter of the drawn one over
    the image's rows, and follows the drawn baseline (measured by projecting points 3 and 30 units along view 0's
    rays of the top, centre and bottom rows into both rectified views)."""
    from renderer.products.stereo.plan import pair_cameras

    changes = {}
    for B in (0.05, 0.025):
        c0, c1, _, _ = pair_cameras("street", kinds, 160, 120, np.random.default_rng(3), baseline=(B, B),
                                    rectified=True, with_rectification=True)
        rows = []
        for row in (5.5, 60.5, 115.5):
            o, d = c0.rays(np.array([[80.0, row]]))
            X = o[0] + np.array([3.0, 30.0])[:, None] * d[0] / np.linalg.norm(d[0])
            disp = c0.project(X)[:, 0] - c1.project(X)[:, 0]
            assert np.abs(c0.project(X)[:, 1] - c1.project(X)[:, 1]).max() < 1e-6  # rows exact
            rows.append(disp[0] - disp[1])  # the change of disparity from 3 to 30 units: the baseline's share
        changes[B] = np.array(rows)
    for B, ch in changes.items():
        assert np.all(np.sign(ch) == np.sign(ch[1])), (B, ch)
        assert np.all(np.abs(ch / ch[1] - 1) <= 0.3), (B, ch)  # 0.23 at most when written
    np.testing.assert_allclose(changes[0.025] / changes[0.05], 0.5, rtol=0.1)  # it follows the baseline

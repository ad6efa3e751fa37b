"""Stereo datasets for training: dense exact ground truth, rectified pairs, calibrations, loader, variety."""

import json
from collections import Counter
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest
from conftest import make_camera

import cameras
import renderer
from renderer.pipeline.imageio import read_pfm, write_pfm
from renderer.pipeline.render import load_scene
from renderer.products.stereo import dataset as stereo
from renderer.products.stereo.truth import NO_HIT, OCCLUDED, OUTSIDE, VISIBLE, opencv_calibration

W, H = 64, 48


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("st") / "ds"
    stereo.generate(out, pairs=4, kinds=["two-slit", "pencil"], scene_names=["cornell-box", "random"], width=W,
                    height=H, spp=4, seed=11, split=(0.5, 0.25, 0.25), stream=open("/dev/null", "w"))  # noqa: SIM115
    return out


@pytest.fixture(scope="module")
def rectified(tmp_path_factory):
    out = tmp_path_factory.mktemp("st") / "rect"
    stereo.generate(out, pairs=2, rectified=True, scene_names=["checker-room", "random"], width=W, height=H, spp=2,
                    seed=3, rays=True, stream=open("/dev/null", "w"))  # noqa: SIM115
    return out


def _model_hits(scene_obj, cam, px):
    """Independent re-cast: the camera model's float64 rays (not the sensor's), intersected by Mitsuba."""
    o, d = cam.rays(px)
    ray = mi.Ray3f(mi.Point3f(*[mi.Float(o[:, k].astype(np.float32)) for k in range(3)]),
                   mi.Vector3f(*[mi.Float(d[:, k].astype(np.float32)) for k in range(3)]))
    si = scene_obj.ray_intersect(ray)
    return np.array(si.p, dtype=np.float64).reshape(3, -1).T, np.array(si.is_valid(), dtype=bool)


def test_files_codes_and_readme(dataset):
    p = dataset / "pair_0000"
    for f in ("im0.exr", "im1.exr", "gt0.exr", "gt1.exr", "depth0.pfm", "depth1.pfm", "status0.png", "status1.png",
              "cam0.json", "cam1.json", "matches.npz", "mask0nocc.png", "epipolar.json", "epipolar.png"):
        assert (p / f).is_file(), f
    assert not (p / "calib0.json").exists()  # two-slit and pencil views have no OpenCV calibration
    readme = (dataset / "README.md").read_text()
    for code in ("| 0 |", "| 64 |", "| 128 |", "| 255 |", "corr.X/Y", "(i + 0.5, j + 0.5)"):
        assert code in readme
    man = json.loads((dataset / "dataset.json").read_text())
    assert man["version"] == 5 and {e["split"] for e in man["pairs"]} <= {"train", "val", "test"}


def test_dense_truth_agrees_with_an_independent_recast(dataset):
    """Depth, points, correspondences and each status code, against the camera model's own rays."""
    ds = stereo.StereoDataset(dataset)
    for i in range(len(ds)):
        pair = ds.pair(i)
        cam0, cam1 = pair.cameras
        sc = load_scene(pair.info["scene"], cam0, spp=1)
        it = ds[i]
        jj, ii = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
        px = np.stack([ii.ravel(), jj.ravel()], axis=1)
        hit, ok = _model_hits(sc, cam0, px)
        status = it["status0"].ravel()
        assert set(np.unique(status)) <= {NO_HIT, OUTSIDE, OCCLUDED, VISIBLE} and (status == VISIBLE).sum() > 100
        np.testing.assert_array_equal(ok, status != NO_HIT)
        depth = it["depth0"].ravel()
        assert np.all(np.isinf(depth[~ok]))
        ref = np.linalg.norm(hit[ok] - cam0.retina_points(px[ok]), axis=1)
        # float32 hits of float32 rays: agree to 1e-4 of the distance except at silhouettes (a few pixels)
        close = np.abs(depth[ok] - ref) <= 1e-4 * ref + 1e-5
        assert close.mean() > 0.98, close.mean()
        vis = status == VISIBLE
        corr = it["corr0"].reshape(-1, 2)
        assert np.all(np.isnan(corr[~vis])) and np.all(np.isfinite(corr[vis]))
        pts = it["points0"].reshape(-1, 3)
        np.testing.assert_allclose(corr[vis], cam1.project(pts[vis].astype(np.float64)), atol=2e-3)
        # visible: view 1's model ray through corr0 hits the same point; occluded: something nearer
        q = corr[vis].astype(np.float64)
        h1, ok1 = _model_hits(sc, cam1, q)
        dist = np.linalg.norm(pts[vis] - cam1.retina_points(q), axis=1)
        same = ok1 & (np.linalg.norm(h1 - pts[vis], axis=1) <= 1e-3 * dist + 1e-5)
        assert same.mean() > 0.98, same.mean()
        occ = status == OCCLUDED
        if occ.any():
            q = cam1.project(pts[occ].astype(np.float64))
            h1, ok1 = _model_hits(sc, cam1, q)
            d_occ = np.linalg.norm(h1 - cam1.retina_points(q), axis=1)
            d_pt = np.linalg.norm(pts[occ] - cam1.retina_points(q), axis=1)
            assert (ok1 & (d_occ < d_pt * (1 - 1e-3))).mean() > 0.9
        out = status == OUTSIDE
        if out.any():
            q = cam1.project(pts[out].astype(np.float64))
            assert not np.any(cam1.in_image(q) & cam1.visible(pts[out].astype(np.float64)))
        del sc


def test_matches_both_directions_satisfy_F(dataset):
    pair = stereo.load(dataset)[1]
    cam0, cam1 = pair.cameras
    m = pair.matches
    F = cameras.epipolar.fundamental_matrix(cam0, cam1)
    for a, b in (("px0", "px1"), ("view1_px0", "view1_px1")):
        assert len(m[a]) > 50
        r = cameras.epipolar.algebraic_residuals(F, m[a], m[b])
        assert r.max() < 1e-9
    # view 1's matches start at view 1's pixel centres
    np.testing.assert_allclose(m["view1_px1"] % 1, 0.5, atol=1e-3)


def test_rectified_pairs_follow_middlebury(rectified):
    ds = stereo.StereoDataset(rectified)
    for i in range(len(ds)):
        p = ds.pair(i).path
        it = ds[i]
        disp = read_pfm(p / "disp0.pfm")
        vis = it["status0"] == VISIBLE
        assert vis.sum() > 200
        x = np.arange(W) + 0.5
        y = (np.arange(H) + 0.5)[:, None]
        np.testing.assert_allclose(it["corr0"][..., 0][vis], np.broadcast_to(x, (H, W))[vis] - disp[vis], atol=1e-4)
        np.testing.assert_allclose(it["corr0"][..., 1][vis], np.broadcast_to(y, (H, W))[vis], atol=1e-4)
        assert np.all(np.isinf(disp[it["status0"] == NO_HIT]))
        # Middlebury's relation Z = baseline f / (d + doffs), with the numbers of calib.txt
        cal = dict(line.split("=", 1) for line in (p / "calib.txt").read_text().splitlines())
        f = float(cal["cam0"].strip("[").split()[0])
        Z = float(cal["baseline"]) * f / (disp[vis] + float(cal["doffs"]))
        gt = stereo.load(rectified)[i].truth(0)
        np.testing.assert_allclose(Z, gt["zdepth"][vis], rtol=1e-4)
        assert float(cal["vmin"]) <= disp[vis].min() and disp[vis].max() <= float(cal["vmax"])
        for v in (0, 1):
            r = np.load(p / f"rays{v}.npz")
            assert r["origins"].shape == (H, W, 3) and np.allclose(np.linalg.norm(r["directions"], axis=2), 1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_opencv_calibration_reprojects_like_the_camera(seed):
    cam = make_camera("pinhole", seed)
    cal = opencv_calibration(cam)
    K, R, t = (np.array(cal[k]) for k in ("K", "R", "t"))
    rng = np.random.default_rng(seed)
    X = cam.retina_points(rng.uniform(0, [cam.width, cam.height], (50, 2)))
    X = X + rng.uniform(1, 5, (50, 1)) * (X - cam.centre[:3])  # points in front, along the rays
    xc = X @ R.T + t
    assert np.all(xc[:, 2] > 0)
    uv = (xc @ K.T)[:, :2] / (xc @ K.T)[:, 2:]
    np.testing.assert_allclose(uv + 0.5, cam.project(X), atol=1e-8)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert opencv_calibration(make_camera("two-slit", seed)) is None


def test_pfm_round_trip_and_layout(tmp_path):
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    a[0, 0] = np.inf
    write_pfm(tmp_path / "a.pfm", a)
    raw = (tmp_path / "a.pfm").read_bytes()
    assert raw.startswith(b"Pf\n4 3\n-1.0\n")
    first_stored_row = np.frombuffer(raw[len(b"Pf\n4 3\n-1.0\n"):][:16], dtype="<f4")
    np.testing.assert_array_equal(first_stored_row, a[-1])  # PFM stores the bottom row first
    np.testing.assert_array_equal(read_pfm(tmp_path / "a.pfm"), a)


def test_loader_items_collate_and_cameras(dataset):
    ds = stereo.StereoDataset(dataset)
    assert len(ds) == 4
    a, b = ds[0], ds[1]
    shapes = {"image0": (H, W, 3), "depth0": (H, W), "points0": (H, W, 3), "corr0": (H, W, 2), "status0": (H, W),
              "map0": (4, 4), "retina0": (3, 3)}
    for k, shp in shapes.items():
        for key in (k, k[:-1] + "1"):
            assert a[key].shape == shp and b[key].shape == shp, key
    assert a["status0"].dtype == np.uint8 and a["image0"].dtype == np.float32
    batch = {k: np.stack([a[k], b[k]]) for k in a}  # what a default collate does
    assert batch["corr1"].shape == (2, H, W, 2)
    cam = ds.camera(2, 1)
    assert isinstance(cam, cameras.LinearCamera)
    np.testing.assert_array_equal(cam.map, ds[2]["map1"])
    np.testing.assert_array_equal(ds[2]["retina1"][1], cam.ex)
    with pytest.raises(IndexError):
        ds[4]
    n = {s: len(stereo.StereoDataset(dataset, split=s)) for s in ("train", "val", "test")}
    assert sum(n.values()) == 4
    with pytest.raises(renderer.RendererError, match="expected one of train, val, test"):
        stereo.StereoDataset(dataset, split="dev")


def test_loader_reads_lazily(dataset, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(dataset, copy)
    gt = copy / "pair_0001" / "gt0.exr"
    gt.write_bytes(b"\0" * gt.stat().st_size)  # same size (the pair still looks complete), unreadable content
    ds = stereo.StereoDataset(copy)  # nothing read yet
    assert len(ds) == 4 and ds[0]["depth0"].shape == (H, W)
    with pytest.raises(Exception, match="gt0.exr"):
        ds[1]
    (copy / "pair_0002" / "gt1.exr").unlink()  # an incomplete pair is not served at all
    assert len(stereo.StereoDataset(copy)) == 3


def test_random_scene_is_new_per_pair_and_reproducible(dataset):
    man = json.loads((dataset / "dataset.json").read_text())
    rnd = [e["scene"] for e in man["pairs"] if e["scene"].startswith("random:")]
    assert len(rnd) == 2 and rnd[0] != rnd[1]
    a = load_scene(rnd[0], stereo.load(dataset)[1].cameras[0], spp=1)
    b = load_scene(rnd[0], stereo.load(dataset)[1].cameras[0], spp=1)
    c = load_scene(rnd[1], stereo.load(dataset)[1].cameras[0], spp=1)
    def boxes(sc):
        return sorted(tuple(float(x) for x in list(s.bbox().min) + list(s.bbox().max)) for s in sc.shapes())

    assert boxes(a) == boxes(b) and boxes(a) != boxes(c)
    assert len(a.shapes()) >= 12


def test_random_viewpoints_stay_in_the_eye_region(tmp_path):
    import scenes

    rng = np.random.default_rng(0)
    for s in ("cornell-box", "street", "random"):
        sc = scenes.get(s)
        lo, hi = (np.array(c) for c in sc.eye_region)
        for _ in range(5):
            cam0, cam1, _ = stereo.pair_cameras(s, ("pinhole", "pinhole"), 32, 24, rng, viewpoints="random")
            c = cam0.retina_points(np.array([16.0, 12.0]))  # look_at centres the retina at the eye
            assert np.all(c >= lo - 1e-9) and np.all(c <= hi + 1e-9)
    # scene-unit baselines are what was asked for
    for _ in range(5):
        cam0, cam1, _ = stereo.pair_cameras("street", ("pinhole", "pinhole"), 32, 24, rng, baseline=(0.5, 0.6),
                                            baseline_in="scene", rectified=True)
        assert 0.5 <= np.linalg.norm(cam1.centre[:3] - cam0.centre[:3]) <= 0.6


@pytest.mark.parametrize("kw, msg", [
    ({"baseline": (0.1, 0.05)}, "0 < MIN <= MAX"),
    ({"baseline": (0.0, 0.05)}, "0 < MIN <= MAX"),
    ({"baseline": (0.1, 1.5)}, "at most 1"),
    ({"rectified": True, "kinds": ["pinhole", "oblique"]}, "pinhole/oblique cannot be rectified"),
    ({"split": (0.5, 0.5)}, "three fractions"),
    ({"viewpoints": "anywhere"}, "expected one of default, random"),
])
def test_bad_options_are_refused_before_writing(tmp_path, kw, msg):
    with pytest.raises(renderer.RendererError, match=msg):
        stereo.generate(tmp_path / "x", pairs=1, width=8, height=6, spp=1, **kw)
    assert not (tmp_path / "x").exists()


def test_older_format_is_refused_with_its_version(dataset, tmp_path):
    import shutil

    copy = tmp_path / "old"
    shutil.copytree(dataset, copy)
    man = json.loads((copy / "dataset.json").read_text())
    man["version"] = 1
    (copy / "dataset.json").write_text(json.dumps(man))
    with pytest.raises(renderer.RendererError, match="format version 1"):
        stereo.StereoDataset(copy)
    with pytest.raises(renderer.RendererError, match="format version 1"):
        stereo.generate(copy, pairs=4, kinds=["two-slit", "pencil"], scene_names=["cornell-box", "random"], width=W,
                        height=H, spp=4, seed=11, split=(0.5, 0.25, 0.25))


@pytest.mark.parametrize("version", [2, 3])
def test_an_older_dataset_is_read_but_not_resumed(dataset, tmp_path, version):
    """Version 3 changed what "visible in both" means (back faces) and the scene plan, version 4 the viewpoints
    (rays start in free space): an older dataset is still read, never extended with pairs planned otherwise."""
    import shutil

    copy = tmp_path / f"v{version}"
    shutil.copytree(dataset, copy)
    man = json.loads((copy / "dataset.json").read_text())
    man["version"] = version
    (copy / "dataset.json").write_text(json.dumps(man))
    assert len(stereo.StereoDataset(copy)) == len(man["pairs"])
    with pytest.raises(renderer.RendererError, match=f"format version {version}"):
        stereo.generate(copy, pairs=5, kinds=["two-slit", "pencil"], scene_names=["cornell-box", "random"], width=W,
                        height=H, spp=4, seed=11, split=(0.5, 0.25, 0.25))


def test_flow_colours():
    from renderer.products.stereo.truth import flow_to_rgb, flow_wheel

    f = np.array([[[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [np.nan, 1.0]]])
    rgb = flow_to_rgb(f, max_flow=1.0)
    np.testing.assert_array_equal(rgb[0, 0], [255, 0, 0])  # right: red
    np.testing.assert_array_equal(rgb[0, 1], [0, 255, 255])  # left: cyan
    np.testing.assert_array_equal(rgb[0, 2], [255, 255, 255])  # no motion: white
    np.testing.assert_array_equal(rgb[0, 3], [0, 0, 0])  # unknown: black
    w = flow_wheel(33)
    np.testing.assert_array_equal(w[16, 32], [255, 0, 0])  # the rim, to the right: red
    np.testing.assert_array_equal(w[0, 0], [0, 0, 0])  # outside the disc


def test_every_kind_pair_meets_every_scene():
    """Scenes cycle with a shift per cycle of kind pairs: with the default 36 kind pairs and 3 scenes, plain
    ``i % 3`` tied each kind pair to one scene (found by a fresh-eyes review)."""
    settings = {"kinds": list(cameras.VIEW_KINDS), "scenes": list(stereo.DEFAULT_SCENES), "seed": 0}
    seen = {}
    for i in range(36 * 3):
        e = stereo.pair_plan(settings, i)
        seen.setdefault(tuple(e["kinds"]), set()).add(e["scene"])
    assert len(seen) == 36 and all(s == set(stereo.DEFAULT_SCENES) for s in seen.values())


@pytest.mark.parametrize("kind_pairs, scene_list", [
    ([("pinhole", "pinhole")], ["random", "street", "checker-room"]),  # every --rectified --kinds pinhole run
    ([("pinhole", "pinhole")], ["checker-room", "street"]),  # gave checker-room only
    ([("two-slit", "pencil"), ("pencil", "oblique")], ["checker-room", "cornell-box", "street", "markers"]),
    (None, list(stereo.DEFAULT_SCENES)),
])
def test_every_listed_scene_comes_in_turn_and_balanced(kind_pairs, scene_list):
    """With one kind pair, (i + i // K) % S stepped by two: only even-indexed scenes (issue 26)."""
    settings = {"kinds": list(cameras.VIEW_KINDS), "scenes": scene_list, "seed": 0, "kind_pairs": kind_pairs}
    k = len(kind_pairs) if kind_pairs else 36
    n = k * len(scene_list) * 2
    counts = Counter(stereo.pair_plan(settings, i)["scene"].split(":")[0] for i in range(n))
    assert set(counts) == set(scene_list) and len(set(counts.values())) == 1, counts  # each scene as often
    first = [stereo.pair_plan(settings, i)["scene"].split(":")[0] for i in range(len(scene_list))]
    assert sorted(first) == sorted(scene_list) or k > 1  # with one kind pair: every scene in the first S pairs


@pytest.mark.parametrize("kw, msg", [
    ({"baseline": (0.1,)}, "two numbers"),
    ({"kind_pairs": [("pinhole", "two-slit")], "kinds": ["pencil"]}, "give one of them"),
])
def test_more_bad_options(tmp_path, kw, msg):
    with pytest.raises(renderer.RendererError, match=msg):
        stereo.generate(tmp_path / "x", pairs=1, width=8, height=6, spp=1, **kw)
    assert not (tmp_path / "x").exists()


def test_an_xml_scene_that_cannot_be_used_is_refused_before_writing(tmp_path):
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from user_scenes import write_room

    scene = write_room(tmp_path / "room")
    broken = scene.with_name("broken.xml")
    broken.write_text(scene.read_text().replace(".obj", "-missing.obj").replace(".ply", "-missing.ply"))
    for path, kw, msg in ((broken, {}, "cannot load"), (scene, {"viewpoints": "random"}, "eye region")):
        with pytest.raises(renderer.RendererError, match=msg):
            stereo.generate(tmp_path / "out", pairs=1, scene_names=[str(path)], width=16, height=12, spp=1, **kw)
        assert not (tmp_path / "out").exists()


def test_items_carry_kinds_scene_split_flow_and_a_transform(dataset):
    """Issue 26 item 6: what a training loop needs beside the arrays, from the files (checked independently)."""
    ds = stereo.StereoDataset(dataset)
    man = json.loads((dataset / "dataset.json").read_text())
    for i in range(len(ds)):
        item, entry = ds[i], man["pairs"][i]
        for v in (0, 1):
            assert item[f"kind{v}"] == cameras.load_camera(dataset / entry["id"] / f"cam{v}.json").type
            ok = np.isfinite(item[f"corr{v}"][..., 0])
            jj, ii = np.nonzero(ok)  # flow = corr - (column + 0.5, row + 0.5)
            np.testing.assert_allclose(item[f"flow{v}"][ok], item[f"corr{v}"][ok] - np.stack([ii, jj], 1) - 0.5,
                                       atol=1e-4)
            assert np.isnan(item[f"flow{v}"][~ok]).all() and f"disp{v}" not in item  # not rectified
        assert item["scene"] == entry["scene"] and item["split"] == entry["split"] in ("train", "val", "test")
    seen = []
    t = stereo.StereoDataset(dataset, transform=lambda it: (seen.append(it["scene"]), it["image0"].shape)[1])
    assert t[0] == (H, W, 3) and seen == [man["pairs"][0]["scene"]]
    with pytest.raises(TypeError, match="`transform`: expected a callable"):
        stereo.StereoDataset(dataset, transform="crop")


def test_rectified_items_carry_the_disparities(rectified):
    ds = stereo.StereoDataset(rectified)
    item = ds[0]
    pair = ds.pair(0).path
    for v in (0, 1):
        np.testing.assert_array_equal(item[f"disp{v}"], read_pfm(pair / f"disp{v}.pfm").astype(np.float32))
    ok = np.isfinite(item["corr0"][..., 0])  # x0 - disp0 = corr0.x (MiddEval3: x_left = x_right + d)
    x0 = np.broadcast_to(np.arange(W) + 0.5, (H, W))
    np.testing.assert_allclose((x0 - item["disp0"])[ok], item["corr0"][..., 0][ok], atol=1e-4)


def test_splits_by_scene_keep_every_scene_in_one_split():
    """Issue 26 item 5: split by pair, the three standard scenes leak across train and test; by scene, none."""
    base = {"kinds": list(cameras.VIEW_KINDS), "scenes": ["checker-room", "cornell-box", "street", "markers",
                                                          "random"], "seed": 4, "split": [0.6, 0.2, 0.2]}
    by_pair, by_scene = {}, {}
    for i in range(200):
        for plan, kw in ((by_pair, {}), (by_scene, {"split_by": "scene"})):
            e = stereo.pair_plan(dict(base, **kw), i)
            plan.setdefault(e["scene"], set()).add(e["split"])
    assert any(len(s) > 1 for s in by_pair.values())  # the leak split by pair has
    assert all(len(s) == 1 for s in by_scene.values())
    named = {sc: next(iter(by_scene[sc])) for sc in base["scenes"] if sc != "random"}
    assert set(named.values()) == {"train", "val", "test"}  # 4 scenes shared 2/1/1: every split has one
    randoms = [next(iter(s)) for sc, s in by_scene.items() if sc.startswith("random:")]
    assert len(randoms) == 40 and set(randoms) == {"train", "val", "test"}  # each random scene its own draw


def test_split_by_scene_is_checked(tmp_path):
    for kw, msg in (({"split_by": "scene"}, "needs `split`"), ({"split": (0.5, 0.5, 0), "split_by": "x"},
                                                             "expected 'pair' or 'scene'")):
        with pytest.raises(renderer.RendererError, match=msg):
            stereo.generate(tmp_path / "x", pairs=1, width=8, height=6, spp=1, **kw)
        assert not (tmp_path / "x").exists()


def test_local_pair_gives_the_true_relative_pose(dataset):
    """X1 = R X0 + t between the local frames, checked on the dataset's own matched world points."""
    ds = stereo.StereoDataset(dataset)
    c0, c1, R, t = ds.local_pair(0)
    (_, F0), (_, F1) = ds.camera(0, 0).local(), ds.camera(0, 1).local()
    X = ds.pair(0).matches["points"][:50]
    X0 = (np.linalg.inv(F0) @ np.c_[X, np.ones(len(X))].T).T[:, :3]
    X1 = (np.linalg.inv(F1) @ np.c_[X, np.ones(len(X))].T).T[:, :3]
    np.testing.assert_allclose(X0 @ R.T + t, X1, atol=1e-9)
    np.testing.assert_allclose(c1.project(X1), ds.camera(0, 1).project(X), atol=1e-6)  # the same camera, local
    assert np.allclose(R.T @ R, np.eye(3)) and c0.kind == ds.camera(0, 0).kind


def test_flow_files_are_middlebury_flo_of_the_correspondences(tmp_path):
    """Issue 26 item 5: `--flow` writes the correspondences as `.flo` (read here with the format's spec, not
    lincam's code): magic 202021.25, width, height, rows of (u, v); 1e10 where not visible in both."""
    out = tmp_path / "fl"
    stereo.generate(out, pairs=1, kinds=["two-slit", "oblique"], width=W, height=H, spp=1, seed=2, flow=True,
                    stream=open("/dev/null", "w"))  # noqa: SIM115
    pair = stereo.load(out)[0]
    for v in (0, 1):
        raw = (pair.path / f"flow{v}.flo").read_bytes()
        assert np.frombuffer(raw[:4], "<f4")[0] == 202021.25 and raw[:4] == b"PIEH"
        w, h = np.frombuffer(raw[4:12], "<i4")
        flo = np.frombuffer(raw[12:], "<f4").reshape(h, w, 2)
        corr = pair.truth(v)["corr"]
        ok = np.isfinite(corr[..., 0])
        assert (w, h) == (W, H) and ok.any() and (~ok).any()
        jj, ii = np.nonzero(ok)
        np.testing.assert_allclose(flo[ok], corr[ok] - np.stack([ii, jj], 1) - 0.5, atol=1e-4)
        assert (flo[~ok] == np.float32(1e10)).all()
    assert json.loads((out / "dataset.json").read_text())["settings"]["flow"] is True

"""Panoramas, slit-scan, GLC mosaics and ODS stereo panoramas."""

from dataclasses import replace

import mitsuba as mi
import numpy as np
import pytest

import cameras
import renderer
import scenes
from renderer.pipeline.check import cast_pixel_centres, check_scene
from renderer.pipeline.render import film_channels, load_scene, scene_dict
from renderer.plugins.sensors.mosaic import Mosaic, mosaic_sensor_dict
from renderer.products.multiperspective.gallery import ods_pair, render_mosaic
from renderer.products.multiperspective.mosaic import preset, tile_cameras
from renderer.products.multiperspective.panorama import PanoramaSpec, panorama_camera, psnr, render_panorama, slit_scan


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


@pytest.mark.parametrize("slit_distance, kind", [(None, "pushbroom"), (8.0, "two-slit")])
def test_panorama_cameras_are_checked(slit_distance, kind):
    cam = panorama_camera(replace(PanoramaSpec(), slit_distance=slit_distance), 256, 48)
    assert cam.type == kind
    res = check_scene(load_scene("street", cam, spp=1), cam)
    assert res.hits > 0.5 * 256 * 48 and res.max < 1e-3, res.row()


def test_pushbroom_columns_see_from_their_path_point():
    spec = PanoramaSpec()
    cam = panorama_camera(spec, 320, 40)
    o, d = cam.rays(np.array([[0.5, 20.0], [160.5, 20.0], [300.5, 20.0]]))
    np.testing.assert_allclose(d[:, 0], 0, atol=1e-12)  # rays normal to the path (x)
    # origins advance along the path at the column spacing
    np.testing.assert_allclose(np.diff(o[:, 0]), [160 * 32 / 320, 140 * 32 / 320], rtol=1e-9)


def test_slit_scan_with_one_column_per_strip_has_the_pushbroom_rays():
    spec = PanoramaSpec()
    W, H = 64, 16
    push = panorama_camera(spec, W, H)
    # the slit-scan pinhole of column c sits on the path above it; its central ray is the pushbroom's
    a = np.asarray(spec.start)
    s = np.linalg.norm(push.ex)
    for c in (0, 17, 63):
        centre = a + (c + 0.5) * s * np.array([1.0, 0, 0])
        o, d = push.rays(np.array([[c + 0.5, 8.0]]))
        line_dir = o[0] - centre
        assert np.linalg.norm(np.cross(line_dir / np.linalg.norm(line_dir), d[0])) < 1e-12


def test_slit_scan_converges_to_the_single_render():
    W, H = 96, 16
    spec = PanoramaSpec()
    ref = render_panorama("street", spec, W, H, spp=512, seed=1, rfilter={"type": "box"})["rgb"]
    coarse, _ = slit_scan("street", spec, W, H, 2, spp=512, seed=2)
    fine, _ = slit_scan("street", spec, W, H, 48, spp=512, seed=2)
    assert psnr(fine, ref) > psnr(coarse, ref) + 1.0


def test_pinhole_mosaic_equals_the_pinhole_image():
    W, H = 64, 48
    m = preset("pinhole", W, H, grid=(4, 3))
    a = render_mosaic("cornell-box", m, spp=16, seed=0)
    pin = cameras.look_at("pinhole", (0, 0, 3.9), (0, 0, 0), fov=40, width=W, height=H)
    d = scene_dict("cornell-box", pin, spp=16)
    sc = mi.load_dict(d)
    mi.render(sc, spp=16, seed=0)
    b = film_channels(sc.sensors()[0].film())["rgb"]
    assert np.abs(a - b).mean() < 1e-4 * b.mean()
    assert all(k == "pinhole" for _, k in tile_cameras(m))


def mosaic_scene(m, scene="checker-room"):
    d = scenes.get(scene).build()
    d["sensor"] = mosaic_sensor_dict(m, spp=1)
    return mi.load_dict(d)


def test_every_tile_passes_its_own_projection_check():
    W, H = 96, 72
    sc = scenes.get("checker-room")
    m = preset("cubist", W, H, grid=(4, 3), strength=0.04, seed=1, eye=sc.eye, target=sc.target, fov=sc.fov)
    tiles = tile_cameras(m)
    assert {k for _, k in tiles} <= {"two-slit", "pencil", "oblique", "pushbroom", "pinhole"}
    scene = mosaic_scene(m)
    centres, pts, valid = cast_pixel_centres(scene, None)
    nx, ny = m.grid
    gx, gy = centres[:, 0] * nx / W, centres[:, 1] * ny / H
    ci, cj = np.floor(gx).astype(int), np.floor(gy).astype(int)
    upper = (gx - ci) + (gy - cj) <= 1
    tri = 2 * (cj * nx + ci) + (~upper)
    worst = 0.0
    for t, (cam, _) in enumerate(tiles):
        sel = valid & (tri == t)
        if cam is None or not sel.any():
            continue
        err = np.linalg.norm(cam.project(pts[sel]) - centres[sel], axis=1)
        worst = max(worst, float(err.max()))
    assert worst < 1e-3


def test_shared_edges_have_identical_rays_from_both_sides():
    W, H = 80, 60
    m = preset("cubist", W, H, grid=(4, 3), strength=0.05, seed=2)
    s = mi.load_dict(mosaic_sensor_dict(m))
    # points on the diagonal of cell (1, 1) and on the vertical edge x = 20, approached from both sides
    t = np.linspace(0.1, 0.9, 9)
    diag = np.stack([20 + 20 * t, 20 + 20 * (1 - t)], axis=1)
    vert = np.stack([np.full_like(t, 40.0), 20 + 20 * t], axis=1)
    for pts, nrm in ((diag, np.array([1.0, 1.0]) / np.sqrt(2)), (vert, np.array([1.0, 0.0]))):
        eps = 1e-3
        rays = []
        for sgn in (-1, 1):
            q = pts + sgn * eps * nrm
            r, _ = s.sample_ray(0.0, 0.5, mi.Point2f(q[:, 0] / W, q[:, 1] / H), mi.Point2f(0.5, 0.5))
            rays.append((np.array(r.o).T, np.array(r.d).T))
        assert np.abs(rays[0][0] - rays[1][0]).max() < 1e-4 and np.abs(rays[0][1] - rays[1][1]).max() < 1e-4


def test_mosaic_file_round_trip_and_errors(tmp_path):
    m = preset("multi-center", 40, 30, grid=(2, 2), strength=0.05)
    m.save(tmp_path / "m.json")
    back = Mosaic.load(tmp_path / "m.json")
    np.testing.assert_array_equal(back.rays, m.rays)
    d = m.to_dict()
    d["rays"] = d["rays"][:2]
    with pytest.raises(cameras.CameraError, match="`rays` must have shape"):
        Mosaic.from_dict(d)


def test_ods_has_no_vertical_disparity():
    res = ods_pair("street", 128, 64, 0.032, centre=(0, 1.2, 2.0), spp=4)
    for eye in ("left", "right"):
        assert res[f"{eye}_reprojection_max_px"] < 1e-2  # the closed form agrees with the rendered rays
        assert res[f"{eye}_vertical_disparity_max_px"] < 1e-9


def test_cli_panorama_and_mosaic(tmp_path, capsys):
    from renderer.cli import main
    assert main(["panorama", "--out", str(tmp_path / "p.png"), "--width", "128", "--height", "24", "--spp", "4"]) == 0
    assert main(["panorama", "--out", str(tmp_path / "x.exr"), "--width", "128", "--height", "24", "--spp", "4",
                 "--slit-distance", "6"]) == 0
    assert main(["panorama", "--out", str(tmp_path / "s.png"), "--width", "128", "--height", "24", "--spp", "4",
                 "--method", "slit-scan", "--strips", "8"]) == 0
    assert main(["panorama", "--out", str(tmp_path / "o.png"), "--width", "64", "--height", "32", "--spp", "4",
                 "--stereo"]) == 0
    assert (tmp_path / "o_left.png").exists() and (tmp_path / "o_right.png").exists()
    printed = capsys.readouterr().out
    assert "left: ok: reprojection max" in printed and "right: ok:" in printed
    assert "(tolerance 0.01 px each)" in printed
    assert "lie inside the viewing circle (radius" in printed and "no stereo match" in printed
    assert main(["mosaic", "cubist", "--out", str(tmp_path / "c.png"), "--width", "64", "--height", "48", "--spp", "4",
                 "--save-mosaic", str(tmp_path / "c.json")]) == 0
    assert main(["mosaic", str(tmp_path / "c.json"), "--out", str(tmp_path / "c2.png"), "--spp", "4"]) == 0
    assert main(["mosaic", "faux-animation", "--out", str(tmp_path / "anim"), "--width", "32", "--height", "24",
                 "--spp", "2", "--frames", "3"]) == 0
    assert len(list((tmp_path / "anim").glob("frame_*.png"))) == 3


def test_faux_animation_to_a_png_name_numbers_the_frames(tmp_path, capsys):
    from renderer.cli import main

    assert main(["mosaic", "faux-animation", "--out", str(tmp_path / "x.png"), "--width", "16", "--height", "12",
                 "--spp", "1", "--frames", "3"]) == 0
    assert sorted(p.name for p in tmp_path.glob("x_*.png")) == ["x_000.png", "x_001.png", "x_002.png"]
    assert not (tmp_path / "x.png").exists()
    out = capsys.readouterr().out
    assert "[3/3 100%]" in out and "x_002.png" in out
    assert main(["mosaic", "faux-animation", "--out", str(tmp_path / "x.jpg"), "--frames", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expected a folder or a name ending in .png" in err[0], err


def test_panorama_warns_when_the_path_misses_the_scene(tmp_path, capsys):
    from renderer.cli import main

    args = ["--width", "128", "--height", "24", "--spp", "4"]
    assert main(["panorama", "--scene", "street", "--out", str(tmp_path / "s.png"), *args]) == 0
    assert "warning" not in capsys.readouterr().err
    assert main(["panorama", "--scene", "cornell-box", "--out", str(tmp_path / "c.png"), *args]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lincam: warning:") and "of the panorama is black" in err[0], err

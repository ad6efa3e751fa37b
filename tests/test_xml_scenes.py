"""Users' Mitsuba XML scenes: read as Mitsuba reads them, cameras matched to their sensors, every product on them.

The scenes are written here (see ``user_scenes.py``): OBJ/PLY meshes, ``<include>`` fragments (nested),
``<default>`` parameters, ``<ref>`` materials, a sensor with its own film, box filter and stratified sampler,
coordinates in the hundreds (a 550-unit room seen from 800 units out).
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from conftest import one_line_error
from user_scenes import EYE, write_mixed_emitters, write_obj_box, write_room

import cameras
import renderer
from renderer.cli import main
from renderer.pipeline.check import check_scene
from renderer.pipeline.imageio import read_exr
from renderer.pipeline.render import default_camera, load_scene, render
from renderer.pipeline.xmlscene import camera_from_sensor, camera_note, scene_settings, scene_view

KINDS = cameras.VIEW_KINDS
pytest_plugins = ["pytester"]


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    return write_room(tmp_path_factory.mktemp("room"))


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    return write_mixed_emitters(tmp_path_factory.mktemp("mixed"))


# ------------------------------------------------------------------ Mitsuba's reading of the file
def test_sensor_film_sampler_integrator_found_in_includes(room):
    import mitsuba as mi

    s = scene_settings(room)
    ref = mi.load_file(str(room))  # Mitsuba's own reading
    assert s["sensors"] == len(ref.sensors()) == 1
    assert s["sensor"]["type"] == "perspective"
    assert s["film"]["width"] == s["film"]["height"] == 64 == ref.sensors()[0].film().size()[0]
    assert s["film"]["rfilter"]["type"] == "box" and "BoxFilter" in str(ref.sensors()[0].film())
    assert s["sampler"] == {"type": "stratified", "sample_count": 16}
    assert s["integrator"] == {"type": "path", "max_depth": 4}
    assert "max_depth = 4" in str(ref.integrator())
    # $res / $spp substitution, as mi.load_file's keyword arguments
    s2 = scene_settings(room, params={"res": 24, "spp": 9})
    assert s2["film"]["width"] == 24 and s2["sampler"]["sample_count"] == 9
    assert mi.load_file(str(room), res="24").sensors()[0].film().size()[0] == 24


def test_render_keeps_the_scenes_settings_and_flags_override(room, tmp_path, capsys):
    out = tmp_path / "a.exr"
    assert main(["render", str(room), "--camera", "two-slit", "--out", str(out), "--quiet"]) == 0
    ch, meta = read_exr(out)
    st = json.loads(meta["settings"])
    assert st["integrator"] == {"type": "path", "max_depth": 4}
    assert st["sampler"]["type"] == "stratified" and st["spp"] == 16 and st["sampler"]["sample_count"] == 16
    assert st["film"]["rfilter"] == {"type": "box"} and st["film"]["pixel_format"] == "rgb"
    assert st["scene_sensor"]["type"] == "perspective" and st["sensor_index"] == 0
    assert ch["R"].shape == (64, 64)  # the scene's film size (the camera matched to its sensor)
    assert json.loads(meta["camera"])["type"] == "two-slit"
    out2 = tmp_path / "b.exr"
    assert main(["render", str(room), "--camera", "two-slit", "--out", str(out2), "--quiet", "--integrator",
                 "direct", "--filter", "gaussian", "--spp", "4", "--width", "32", "--height", "24"]) == 0
    ch2, meta2 = read_exr(out2)
    st2 = json.loads(meta2["settings"])
    assert st2["integrator"] == {"type": "direct"} and st2["spp"] == 4 and st2["sampler"]["sample_count"] == 4
    assert st2["film"]["rfilter"] == {"type": "gaussian"} and st2["sampler"]["type"] == "stratified"
    assert ch2["R"].shape == (24, 32)
    assert "direct" in capsys.readouterr().out


def test_nested_includes_defaults_refs_and_one_integrator(tmp_path):
    """The sensor and integrator two includes deep, a `$param` used there, a material by `<ref>`: lincam adds
    no second integrator and renders the included integrator (here `direct`)."""
    (tmp_path / "inc" / "deeper").mkdir(parents=True)
    write_obj_box(tmp_path / "m" / "block.obj", (-100, -100, -100), (100, 100, 100), rot_deg=30)
    (tmp_path / "inc" / "deeper" / "cam.xml").write_text("""<scene version="3.0.0">
  <integrator type="direct"/>
  <sensor type="perspective"><float name="fov" value="30"/>
    <transform name="to_world"><lookat origin="300, 250, -600" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$w"/><integer name="height" value="20"/></film>
  </sensor>
</scene>""")
    (tmp_path / "inc" / "view.xml").write_text('<scene version="3.0.0"><include filename="inc/deeper/cam.xml"/>'
                                               '</scene>')
    (tmp_path / "s.xml").write_text("""<scene version="3.0.0">
  <default name="w" value="30"/>
  <include filename="inc/view.xml"/>
  <bsdf type="diffuse" id="mat"><rgb name="reflectance" value="0.5, 0.6, 0.7"/></bsdf>
  <shape type="obj"><string name="filename" value="m/block.obj"/><ref id="mat"/></shape>
  <emitter type="constant"/>
</scene>""")
    cam = default_camera(str(tmp_path / "s.xml"), "pinhole", None, None)
    assert (cam.width, cam.height) == (30, 20)
    np.testing.assert_allclose(cam.centre[:3] / cam.centre[3], [300, 250, -600], atol=1e-9)
    res = render(str(tmp_path / "s.xml"), cam, seed=1)
    assert res.settings["integrator"] == {"type": "direct"} and res.settings["spp"] == 4
    assert res.rgb.shape == (20, 30, 3) and res.rgb.mean() > 0.1


def test_render_api_honours_every_argument(room):
    cam = default_camera(str(room), "oblique", 32, 24)
    base = render(str(room), cam, spp=4, seed=0)
    depth = render(str(room), cam, spp=4, integrator={"type": "depth"})
    assert depth.settings["integrator"] == {"type": "depth"}
    assert 700 < float(np.median(depth.rgb[..., 0])) < 1500  # distances, not radiance
    assert float(base.rgb.max()) < 100
    crop = render(str(room), cam, spp=4, crop=(8, 4, 16, 12))
    assert crop.rgb.shape == (12, 16, 3)
    other = render(str(room), cam, spp=2, seed=5, rfilter={"type": "tent"}, sampler="independent",
                   aovs=("depth",), params={"res": 20})
    assert other.settings["film"]["rfilter"] == {"type": "tent"} and other.settings["sampler"]["type"] == "independent"
    assert other.settings["spp"] == 2 and other.settings["seed"] == 5 and other.settings["params"] == {"res": "20"}
    assert other.channels["depth"].shape == (24, 32) and np.nanmax(other.channels["depth"]) > 700
    assert not np.allclose(render(str(room), cam, spp=4, seed=1).rgb, base.rgb)  # the seed is used


def test_sensor_index_picks_the_sensor(tmp_path, capsys):
    second = """<sensor type="perspective"><float name="fov" value="25"/>
        <transform name="to_world"><lookat origin="600, 300, -500" target="278, 273, 280" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
        <film type="hdrfilm"><integer name="width" value="40"/><integer name="height" value="30"/></film>
    </sensor>"""
    import mitsuba as mi

    p = write_room(tmp_path, extra_sensors=second)
    assert len(mi.load_file(str(p)).sensors()) == 2
    v = scene_view(p, 1)
    assert (v.width, v.height) == (40, 30) and np.allclose(v.eye, [600, 300, -500])
    assert abs(v.fov - 25) < 1e-4
    ref = mi.load_file(str(p)).sensors()[1]
    assert tuple(ref.film().size()) == (40, 30)
    out = tmp_path / "cam.json"
    assert main(["camera", "pinhole", "--scene", str(p), "--sensor-index", "1", "--out", str(out)]) == 0
    cam = cameras.load_camera(out)
    np.testing.assert_allclose(cam.centre[:3] / cam.centre[3], [600, 300, -500], atol=1e-9)
    exr = tmp_path / "s1.exr"
    assert main(["render", str(p), "--camera", "oblique", "--sensor-index", "1", "--out", str(exr), "--quiet"]) == 0
    st = json.loads(read_exr(exr)[1]["settings"])
    assert st["sensor_index"] == 1 and st["spp"] == 2 and st["sampler"]["type"] == "independent"
    msg = one_line_error(capsys, ["render", p, "--camera", "oblique", "--sensor-index", "2", "--out",
                                  tmp_path / "x.exr"])
    assert "`sensor_index`: expected 0..1" in msg and "2 sensors" in msg and not (tmp_path / "x.exr").exists()


# ------------------------------------------------------------------ cameras matched to the scene's sensor
def test_camera_file_from_the_scenes_sensor(room, tmp_path, capsys):
    for kind in KINDS:
        out = tmp_path / f"{kind}.json"
        assert main(["camera", kind, "--scene", str(room), "--out", str(out)]) == 0
        d = json.loads(out.read_text())
        assert d["type"] == kind and (d["width"], d["height"]) == (64, 64)
        assert "matched to sensor 0 (perspective, 64x64)" in d["comment"] and "units" in d["comment"]
        cam = cameras.load_camera(out)  # the file reads back
        assert cam.type == kind
    pin = cameras.load_camera(tmp_path / "pinhole.json")
    np.testing.assert_allclose(pin.centre[:3] / pin.centre[3], EYE, atol=1e-9)
    two = cameras.load_camera(tmp_path / "two-slit.json")
    D = scene_view(room).depth[1]
    gap = np.linalg.norm(np.cross(two.slits[0][:3], two.slits[1][:3]))  # slit directions are orthogonal
    assert gap > 0 and "0.4 x median depth" in json.loads((tmp_path / "two-slit.json").read_text())["comment"]
    assert 800 < D < 1200  # the back wall is 1359 units away, the boxes nearer


def test_pinhole_renders_equal_to_the_scenes_own_sensor(room):
    """Same seed, same film, box filter, stratified sampler and integrator as the scene's perspective sensor."""
    import mitsuba as mi

    own = np.array(mi.render(mi.load_file(str(room)), spp=16, seed=3))
    cam = default_camera(str(room), "pinhole", None, None)
    ours = render(str(room), cam, seed=3).rgb
    assert ours.shape == own.shape
    rel = float(np.mean(np.abs(ours - own)) / np.mean(own))
    assert rel <= 1e-3, rel


def test_orthographic_sensor(tmp_path):
    import mitsuba as mi

    p = write_room(tmp_path, sensor="orthographic")
    v = scene_view(p)
    assert v.sensor_type == "orthographic" and abs(np.linalg.norm(v.retina[1]) * v.width - 600) < 1e-3
    cam = camera_from_sensor("orthographic", v)
    own = np.array(mi.render(mi.load_file(str(p)), spp=16, seed=2))
    ours = render(str(p), cam, seed=2).rgb
    assert float(np.mean(np.abs(ours - own)) / np.mean(own)) <= 1e-3
    res = check_scene(load_scene(str(p), cam, spp=1), cam)
    assert res.ok and res.hits > 1000, res.row()


@pytest.mark.parametrize("scene, kind", [
    (s, k) for s in ("room", "mixed") for k in KINDS])
def test_every_kind_reprojects_within_a_thousandth_px(kind, scene, request, capsys):
    path = request.getfixturevalue(scene)
    rc = main(["check", str(path), "--camera", kind])
    out = capsys.readouterr()
    assert rc == 0, out.out + out.err
    assert "ok" in out.out


@pytest.mark.parametrize("kind", KINDS)
def test_mixed_emitters_under_ptracer_agree_with_path(mixed, kind):
    """Spot, point, area and environment lights: the scene's own light tracer through a linear camera agrees
    with the path tracer over the pixels that see the scene (mean within 3 %, 8x8 blocks within 15 %).

    The pixels that see the environment map directly are left out: Mitsuba's ptracer connects an infinite
    emitter to the sensor from one reference point (the sensor's to_world translation), which is exact for a
    central camera placed there only (README, "Mitsuba XML scenes")."""
    from scipy.ndimage import binary_erosion

    from renderer.pipeline.check import cast_pixel_centres

    cam = camera_from_sensor(kind, scene_view(mixed), 32, 32)
    _, _, valid = cast_pixel_centres(load_scene(str(mixed), cam, spp=1), cam)
    m = binary_erosion(valid.reshape(32, 32), iterations=1)  # whole pixels on geometry
    assert m.sum() > 150
    pt = render(str(mixed), cam, spp=512, seed=1)
    assert pt.settings["integrator"]["type"] == "ptracer"
    path = render(str(mixed), cam, spp=512, seed=2, integrator={"type": "path", "max_depth": 4})
    a, b = pt.rgb.mean(axis=2), path.rgb.mean(axis=2)
    assert b[m].mean() > 0.05
    assert abs(a[m].mean() / b[m].mean() - 1) < 0.03
    blk = lambda x: np.where(m, x, 0).reshape(4, 8, 4, 8).sum(axis=(1, 3))  # noqa: E731
    n = m.reshape(4, 8, 4, 8).sum(axis=(1, 3))
    big = n > 16
    assert np.all(np.abs(blk(a)[big] / blk(b)[big] - 1) < 0.15)


# ------------------------------------------------------------------ bad input
def test_bad_xml_inputs(tmp_path, capsys):
    out = tmp_path / "o.exr"
    (tmp_path / "broken.xml").write_text('<scene version="3.0.0"><shape type="sphere"></scene>')
    msg = one_line_error(capsys, ["render", tmp_path / "broken.xml", "--camera", "pinhole", "--out", out])
    assert "cannot parse" in msg and "broken.xml" in msg
    (tmp_path / "nomesh.xml").write_text('<scene version="3.0.0"><shape type="obj"><string name="filename" '
                                         'value="gone.obj"/></shape></scene>')
    cam = tmp_path / "cam.json"
    make = cameras.look_at("oblique", [0, 0, -5], [0, 0, 0], width=16, height=12)
    cameras.save_camera(make, cam)
    msg = one_line_error(capsys, ["render", tmp_path / "nomesh.xml", "--camera", cam, "--out", out])
    assert "gone.obj" in msg and "cannot load" in msg
    (tmp_path / "noinc.xml").write_text('<scene version="3.0.0"><include filename="parts/none.xml"/></scene>')
    msg = one_line_error(capsys, ["render", tmp_path / "noinc.xml", "--camera", cam, "--out", out])
    assert "none.xml" in msg and "not found" in msg
    for typ in ("thinlens", "radiancemeter"):
        (tmp_path / f"{typ}.xml").write_text(f'<scene version="3.0.0"><sensor type="{typ}">'
                                             '<float name="aperture_radius" value="0.1"/>'
                                             '<float name="focus_distance" value="5"/></sensor>'
                                             '<shape type="sphere"/></scene>' if typ == "thinlens" else
                                             f'<scene version="3.0.0"><sensor type="{typ}"><film type="hdrfilm">'
                                             '<integer name="width" value="1"/><integer name="height" value="1"/>'
                                             '<rfilter type="box"/></film></sensor><shape type="sphere"/></scene>')
        msg = one_line_error(capsys, ["render", tmp_path / f"{typ}.xml", "--camera", "two-slit", "--out", out])
        assert f"{typ!r} sensor" in msg and "perspective, orthographic" in msg
        msg = one_line_error(capsys, ["camera", "pinhole", "--scene", tmp_path / f"{typ}.xml"])
        assert "no linear camera equivalent" in msg
        # with a camera file the scene's sensor type does not matter (it gives film and sampler only)
        assert main(["render", str(tmp_path / f"{typ}.xml"), "--camera", str(cam), "--out",
                     str(tmp_path / f"{typ}.png"), "--quiet", "--spp", "1"]) == 0
    # a sensor Mitsuba itself refuses (a radiancemeter on its default 768x576 film): Mitsuba's reason, even
    # with a camera file (lincam's sensor would replace it, but mi.load_file fails on it)
    (tmp_path / "rm768.xml").write_text('<scene version="3.0.0"><sensor type="radiancemeter"/><shape type="sphere"/>'
                                        '</scene>')
    msg = one_line_error(capsys, ["render", tmp_path / "rm768.xml", "--camera", cam, "--out", out])
    assert "Mitsuba cannot load it" in msg and "1x1" in msg
    (tmp_path / "nosensor.xml").write_text('<scene version="3.0.0"><shape type="sphere"/></scene>')
    msg = one_line_error(capsys, ["camera", "oblique", "--scene", tmp_path / "broken.xml", "--out",
                                  tmp_path / "c.json"])
    assert "cannot parse" in msg and not (tmp_path / "c.json").exists()
    msg = one_line_error(capsys, ["check", tmp_path / "nosensor.xml", "--camera", "pinhole"])
    assert "has no <sensor>" in msg
    msg = one_line_error(capsys, ["check", tmp_path / "nosensor.xml", "--camera", cam, "--sensor-index", "1"])
    assert "`sensor_index`: expected 0" in msg
    assert not out.exists() and not out.with_suffix(".png").exists()


# ------------------------------------------------------------------ every product on the user's scene
def test_panorama_on_the_users_scene(room, tmp_path, capsys):
    out = tmp_path / "pano.png"
    assert main(["panorama", "--scene", str(room), "--out", str(out), "--width", "96", "--height", "24",
                 "--spp", "4", "--length", "500"]) == 0
    text = capsys.readouterr().out
    assert "path: 500 scene units along the view's right vector [-1.0, 0.0, 0.0], centred on the eye " \
           "[278.0, 273.0, -800.0]" in text and out.exists()
    from renderer.products.multiperspective.panorama import PanoramaSpec, panorama_camera

    v = scene_view(room)
    spec = PanoramaSpec(start=tuple(v.eye - 250 * v.right), end=tuple(v.eye + 250 * v.right), look=tuple(v.forward),
                        up=tuple(v.up), retina_distance=1.0)
    cam = panorama_camera(spec, 96, 24)
    res = check_scene(load_scene(str(room), cam, spp=1), cam)
    assert res.ok and res.hits > 1000, res.row()
    assert main(["panorama", "--scene", str(room), "--out", str(tmp_path / "ss.png"), "--width", "64",
                 "--height", "16", "--spp", "2", "--method", "slit-scan", "--strips", "8"]) == 0
    capsys.readouterr()
    assert main(["panorama", "--scene", str(room), "--out", str(tmp_path / "ods.png"), "--width", "64",
                 "--height", "32", "--spp", "2", "--stereo"]) == 0  # ODS circle at the eye, radius in scene units
    text = capsys.readouterr().out
    assert (tmp_path / "ods_left.png").exists() and "left: ok: reprojection max" in text
    rep = [float(t.split("reprojection max ")[1].split(" px")[0]) for t in text.splitlines() if "reprojection" in t]
    assert len(rep) == 2 and max(rep) < 1e-3


def test_demo_on_the_users_scene(room, tmp_path, capsys):
    assert main(["demo", "--scenes", str(room), "--kinds", "oblique,pushbroom", "--width", "32", "--height", "24",
                 "--spp", "2", "--out", str(tmp_path / "d")]) == 0
    assert (tmp_path / "d" / "scene" / "oblique.exr").exists() and "2/2 checks passed" in capsys.readouterr().out


def test_mosaic_on_the_users_scene(room, tmp_path, capsys):
    out = tmp_path / "m.png"
    assert main(["mosaic", "cubist", "--scene", str(room), "--out", str(out), "--width", "48", "--height", "36",
                 "--grid", "4", "3", "--spp", "4"]) == 0
    from renderer.products.regression.compare import load_image

    assert load_image(out).rgb.mean() > 0.01  # the room, lit, through 24 tiles
    assert "24 tiles" in capsys.readouterr().out


def test_stereo_on_the_users_scene(room, tmp_path, capsys):
    out = tmp_path / "st"
    assert main(["stereo", "--out", str(out), "--pairs", "2", "--kinds", "pinhole,oblique", "--scenes", str(room),
                 "--width", "48", "--height", "32", "--spp", "2"]) == 0
    ds = json.loads((out / "dataset.json").read_text())
    assert len(ds["pairs"]) == 2 and all(p["matches"] > 100 for p in ds["pairs"])
    D = scene_view(room).depth[1]
    for p in ds["pairs"]:
        c0 = cameras.load_camera(out / p["id"] / "cam0.json")
        c1 = cameras.load_camera(out / p["id"] / "cam1.json")
        mid = lambda c: c.retina_origin + 0.5 * c.width * c.ex + 0.5 * c.height * c.ey  # noqa: E731
        base = np.linalg.norm(mid(c1) - mid(c0))
        assert 0.02 * D < base < 0.12 * D, (base, D)  # 3-8 % of the viewing distance (plus the turn)
        assert np.linalg.norm(mid(c0) - np.array(EYE)) < 0.05 * D


def test_batch_regress_and_fixture_on_the_users_scene(room, tmp_path, capsys, pytester):
    batch = tmp_path / "b.json"
    batch.write_text(json.dumps([{"scene": str(room), "camera": "pushbroom", "out": "o/p.exr", "width": 24,
                                  "height": 16},
                                 {"scene": str(room), "camera": "oblique", "out": "o/q.png", "spp": 2}]))
    assert main(["batch", str(batch)]) == 0
    ch, meta = read_exr(tmp_path / "o" / "p.exr")
    assert ch["R"].shape == (16, 24) and json.loads(meta["settings"])["spp"] == 16  # the scene's sample count
    assert (tmp_path / "o" / "q.png").exists()
    suite = tmp_path / "suite.toml"
    suite.write_text(f"""[defaults]
spp = 64
ref_spp = 4096
width = 16
height = 12

[[case]]
name = "room-two-slit"
scene = "{room}"
camera = "oblique"
reference = "refs/room-oblique.exr"
""")
    assert main(["regress", str(suite), "--update"]) == 0
    assert main(["regress", str(suite)]) == 0
    # the pytest fixture accepts the reference regress wrote, kept next to a user's test
    (pytester.path / "refs").mkdir()
    shutil.copy(tmp_path / "refs" / "room-oblique.exr", pytester.path / "refs" / "room-oblique.exr")
    pytester.makepyfile(test_room=f"""
def test_room(lincam_image_regression):
    res = lincam_image_regression({str(room)!r}, "oblique", "refs/room-oblique.exr", spp=64, width=16, height=12)
    assert res.same
""")
    pytester.runpytest_subprocess("-p", "no:cacheprovider").assert_outcomes(passed=1)
    # a wrong picture is caught: the reference against another camera kind
    bad = tmp_path / "bad.toml"
    bad.write_text(suite.read_text().replace('camera = "oblique"', 'camera = "pushbroom"'))
    assert main(["regress", str(bad)]) != 0


def test_view_depth_and_units(room):
    v = scene_view(room)
    assert np.allclose(v.eye, EYE) and np.allclose(v.forward, [0, 0, 1]) and np.allclose(v.up, [0, 1, 0])
    assert abs(v.fov - 39.3077) < 1e-4 and (v.width, v.height) == (64, 64)
    near, med, far = v.depth
    assert 795 < near < med < far < 1365  # the room's front opening is 800 units out, its back wall 1359
    assert abs(v.extent - 2 * math.tan(math.radians(v.fov) / 2) * med) < 1e-6 * med


def test_mosaic_tiles_classify_as_at_the_origin():
    from collections import Counter

    from renderer.products.multiperspective.mosaic import preset, tile_cameras

    def kinds(eye, target):
        m = preset("cubist", 48, 36, grid=(4, 3), strength=0.04, eye=eye, target=target, fov=39.3)
        return Counter(k for _, k in tile_cameras(m))

    near = kinds((0, 0, 3.9), (0, 0, 0))
    assert set(near) <= set(KINDS) and sum(near.values()) == 24
    assert kinds(EYE, (278, 273, 183)) == near


@pytest.mark.parametrize("mirror", [False, True])
def test_pinhole_has_the_sensors_rays_with_offset_principal_point_and_fov_axis(tmp_path, mirror):
    """fov_axis="y", a principal point offset, a 4:3 film and (optionally) a mirroring to_world: the pinhole's
    ray through every pixel position is the sensor's (mirrored sensors: the unmirrored image, stated)."""
    import mitsuba as mi

    write_obj_box(tmp_path / "b.obj", (-50, -50, -50), (50, 50, 50))
    scale = '<scale x="-1"/>' if mirror else ""
    (tmp_path / "s.xml").write_text(f"""<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="30"/><string name="fov_axis" value="y"/>
    <float name="principal_point_offset_x" value="0.1"/><float name="principal_point_offset_y" value="-0.05"/>
    <transform name="to_world">{scale}<lookat origin="120, 80, -300" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="36"/></film>
  </sensor>
  <shape type="obj"><string name="filename" value="b.obj"/></shape>
</scene>""")
    v = scene_view(tmp_path / "s.xml")
    assert v.mirrored == mirror
    cam = camera_from_sensor("pinhole", v)
    assert (cam.width, cam.height) == (48, 36)
    sensor = mi.load_file(str(tmp_path / "s.xml")).sensors()[0]
    rng = np.random.default_rng(4)
    uv = rng.uniform(0, 1, (200, 2))
    s2 = mi.Point2f(mi.Float(uv[:, 0].astype(np.float32)), mi.Float(uv[:, 1].astype(np.float32)))
    ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), s2, mi.Point2f(0.5, 0.5))
    d_mi = np.array(ray.d, dtype=np.float64).reshape(3, -1).T
    px = uv * [48, 36]
    if mirror:
        px[:, 0] = 48 - px[:, 0]
    _, d = cam.rays(px)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d_mi /= np.linalg.norm(d_mi, axis=1, keepdims=True)
    ang = np.linalg.norm(np.cross(d, d_mi), axis=1)  # sin of the angle (arccos of a float32 dot is too coarse)
    assert ang.max() < 3e-6 and np.all(np.sum(d * d_mi, axis=1) > 0), ang.max()
    for kind in ("orthographic", "two-slit", "oblique", "pushbroom"):  # the same image frame as the pinhole
        c = camera_from_sensor(kind, v)
        assert c.ex @ v.right > 0 and c.ey @ v.down > 0 and np.cross(c.ex, c.ey) @ v.forward > 0
        _, dk = c.rays(np.array([[24.0, 18.0]]))
        assert dk[0] @ v.forward > 0.9 * np.linalg.norm(dk[0])
    if mirror:
        assert "mirror image" in camera_note("pinhole", v)


def test_a_sensor_alone_in_an_include_is_replaced(tmp_path, capsys):
    """The case of the issue: the scene's sensor alone in an include, the integrator at the top: the render is
    the camera file's (its size, its rays: the check passes), not the included perspective sensor's."""
    write_obj_box(tmp_path / "m" / "box.obj", (100, 0, 100), (400, 300, 400), rot_deg=20)
    (tmp_path / "cam.xml").write_text("""<scene version="3.0.0"><sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="250, 150, -600" target="250, 150, 250" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="64"/></film>
    </sensor></scene>""")
    (tmp_path / "s.xml").write_text("""<scene version="3.0.0">
        <integrator type="direct"/>
        <include filename="cam.xml"/>
        <shape type="obj"><string name="filename" value="m/box.obj"/></shape>
        <emitter type="constant"/>
    </scene>""")
    cam = cameras.look_at("oblique", [250, 160, -500], [250, 150, 250], width=40, height=30)
    cameras.save_camera(cam, tmp_path / "c.json")
    out = tmp_path / "o.exr"
    assert main(["render", str(tmp_path / "s.xml"), "--camera", str(tmp_path / "c.json"), "--out", str(out),
                 "--quiet", "--spp", "2"]) == 0
    ch, meta = read_exr(out)
    assert ch["R"].shape == (30, 40) and json.loads(meta["settings"])["integrator"] == {"type": "direct"}
    assert main(["check", str(tmp_path / "s.xml"), "--camera", str(tmp_path / "c.json")]) == 0
    assert " ok " in capsys.readouterr().out


def test_render_tile_on_the_users_scene(room, tmp_path, capsys):
    """`render --tile` of an XML scene: its stratified sampler is refused in one line; with `--sampler
    independent` the tiles give the untiled render of the same flags (the scene's box filter, its sampler seed)."""
    flags = ["render", str(room), "--camera", "two-slit", "--width", "40", "--height", "24", "--spp", "4",
             "--seed", "3", "--quiet"]
    line = one_line_error(capsys, flags + ["--tile", "16", "--out", tmp_path / "x.exr"])
    assert "cannot tile with the stratified sampler" in line and "--sampler independent" in line
    assert main(flags + ["--sampler", "independent", "--out", str(tmp_path / "u.exr")]) == 0
    assert main(flags + ["--sampler", "independent", "--tile", "16", "--out", str(tmp_path / "t.exr")]) == 0
    u, t = read_exr(tmp_path / "u.exr")[0], read_exr(tmp_path / "t.exr")[0]
    diff = max(float(np.abs(u[c] - t[c]).max()) for c in "RGB")
    assert diff <= 1e-5 * max(1.0, float(u["R"].max())) and float(u["R"].max()) > 0, diff


def test_width_alone_keeps_the_sensors_aspect(room, tmp_path):
    cam = default_camera(str(room), "pushbroom", 32, None)
    assert (cam.width, cam.height) == (32, 32)  # the room's 64x64 film
    assert main(["camera", "pinhole", "--scene", str(room), "--height", "16", "--out", str(tmp_path / "c.json")]) == 0
    c = json.loads((tmp_path / "c.json").read_text())
    assert (c["width"], c["height"]) == (16, 16)


@pytest.mark.parametrize("kind", ["pinhole", "two-slit"])
def test_kind_camera_at_another_aspect_is_reframed_not_squashed(room, kind):
    """The room's sensor has a 64x64 film; a 64x32 kind camera keeps the horizontal extent, the pixel shape and
    the centre (as Mitsuba's own sensor on a 64x32 film would: it shows less above and below), instead of
    squashing the picture, and still reprojects within 1e-3 px."""
    full = default_camera(str(room), kind, None, None)
    wide = default_camera(str(room), kind, 64, 32)
    assert (full.width, full.height) == (64, 64) and (wide.width, wide.height) == (64, 32)
    np.testing.assert_allclose(wide.ex, full.ex, rtol=1e-12)
    np.testing.assert_allclose(wide.ey, full.ey, rtol=1e-12)  # squashing would double it
    centre = full.retina_points(np.array([32.0, 32.0]))
    np.testing.assert_allclose(wide.retina_points(np.array([32.0, 16.0])), centre, atol=1e-9 * np.abs(centre).max())
    res = check_scene(load_scene(str(room), wide, spp=1), wide)
    assert res.ok, res.row()


def test_a_film_without_a_filter_records_mitsubas_default(tmp_path, capsys):
    """The header says which filter was used even when the scene's film names none (Mitsuba's gaussian)."""
    from renderer.pipeline.imageio import read_exr

    (tmp_path / "s.xml").write_text("""<scene version="3.0.0">
  <integrator type="path"/>
  <sensor type="perspective">
    <float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <emitter type="constant"/>
  <shape type="sphere"><bsdf type="diffuse"/></shape>
</scene>""")
    assert main(["render", str(tmp_path / "s.xml"), "--camera", "pinhole", "--quiet",
                 "--out", str(tmp_path / "r.exr")]) == 0
    assert "gaussian filter" in capsys.readouterr().out
    st = json.loads(read_exr(tmp_path / "r.exr")[1]["settings"])
    assert st["film"]["rfilter"] == {"type": "gaussian"}, st["film"]

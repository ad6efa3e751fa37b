"""The Mitsuba plugins: loading (dict and XML), parameters, kernel reuse, differentials, crops, errors."""

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from conftest import KINDS, make_camera

import cameras
import renderer
from renderer.pipeline.check import check_scene
from renderer.pipeline.render import default_camera, load_scene
from renderer.plugins import PLUGINS, PropertyError, sensor_dict

BASE_KEYS = {"shutter_open", "shutter_open_time", "film.size", "film.crop_size", "film.crop_offset"}


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def film(w=32, h=24):
    return {"type": "hdrfilm", "width": w, "height": h}


TYPED_MIN = {"two_slit": {}, "pushbroom": {}, "pencil": {}, "oblique": {}, "linear_pinhole": {"fov": 50},
             "linear_orthographic": {}}


def test_linear_traverse_keys_are_the_documented_ones():
    cam = make_camera("two-slit", None, width=32, height=24)
    s = mi.load_dict(sensor_dict(cam))
    keys = set(mi.traverse(s).keys()) - BASE_KEYS
    assert keys == set(PLUGINS["linear"].PARAMETERS)
    for k in PLUGINS["linear"].PARAMETERS:
        assert k in PLUGINS["linear"].__doc__
    text = str(s)
    for k in ("map", "retina_origin", "retina_ex", "retina_ey", "near_clip", "far_clip", "to_world"):
        assert k in text


@pytest.mark.parametrize("name", list(TYPED_MIN))
def test_typed_traverse_keys_and_docs(name):
    s = mi.load_dict({"type": name, "film": film(), **TYPED_MIN[name]})
    keys = set(mi.traverse(s).keys()) - BASE_KEYS
    cls = PLUGINS[name]
    assert keys == set(PLUGINS["linear"].PARAMETERS) | set(cls.GEOMETRY)
    for k in cls.GEOMETRY:
        assert k in cls.__doc__
    assert cls.PLUGIN_NAME in str(type(s).__name__).lower() or str(s)


@pytest.mark.parametrize("name", list(TYPED_MIN))
def test_typed_plugins_render_and_check(name):
    sd = mi.cornell_box()
    sd["sensor"] = {"type": name, "film": film(48, 36), **TYPED_MIN[name],
                    "to_world": mi.ScalarTransform4f().look_at([0, 0, 3.9], [0, 0, 0], [0, 1, 0])}
    scene = mi.load_dict(sd)
    s = scene.sensors()[0]
    cam = s.world_camera()
    res = check_scene(scene, cam)
    assert res.hits > 100 and res.max < 1e-3, res.row()


def xyz(v):
    return " ".join(f'{c}="{float(x)!r}"' for c, x in zip("xyz", v))


def test_xml_loading():
    cam = make_camera("pencil", None, width=16, height=12)
    xml = f"""<scene version="3.0.0">
      <sensor type="linear">
        <string name="map" value="{renderer.plugins.format_map(cam.map)}"/>
        <point name="retina_origin" {xyz(cam.retina_origin)}/>
        <vector name="retina_ex" {xyz(cam.ex)}/>
        <vector name="retina_ey" {xyz(cam.ey)}/>
        <float name="near_clip" value="0.1"/>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
      </sensor>
      <shape type="sphere"><point name="center" x="0" y="0" z="4"/><float name="radius" value="1"/></shape>
    </scene>"""
    scene = mi.load_string(xml)
    s = scene.sensors()[0]
    assert s.camera.type == "pencil"
    np.testing.assert_allclose(s.camera.map, cam.map)


def test_parameter_update_reuses_the_kernel():
    cam = default_camera("cornell-box", "two-slit", 32, 24)
    scene = load_scene("cornell-box", cam, spp=2)
    img0 = np.array(mi.render(scene))
    params = mi.traverse(scene.sensors()[0])
    params["retina_origin"] = mi.Point3f(*(cam.retina_origin + [0.2, 0, 0]).tolist())
    params.update()
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()  # clear
    img1 = np.array(mi.render(scene))
    hist = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert hist and all(k.get("cache_hit") for k in hist)
    assert np.abs(img1 - img0).mean() > 1e-3  # the camera did move
    # and the sensor now describes the moved camera
    np.testing.assert_allclose(scene.sensors()[0].camera.retina_origin, cam.retina_origin + [0.2, 0, 0], atol=1e-6)


def _render_kernels(scene, out=None, **kw):
    """Hashes of the JIT kernels launched by ``mi.render(scene, **kw)`` (the image appended to ``out``):
    cache-independent (a cold or warm disk cache gives
    the same hashes; only whether they are compiled differs)."""
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()  # clear
    try:
        img = mi.render(scene, **kw)
        if out is not None:
            out.append(img)
        return [k["hash"] for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)


def _perspective_scene(i):
    """Mitsuba's own Cornell box and `perspective` sensor, with the i-th field of view and pose."""
    d = mi.cornell_box()
    d["sensor"]["fov"] = 30 + 3 * i
    d["sensor"]["to_world"] = mi.ScalarTransform4f().look_at([0.1 * (i % 3), 0.05 * i, 3.9], [0, 0, 0], [0, 1, 0])
    d["sensor"]["film"].update(width=32, height=24)
    d["sensor"]["sampler"]["sample_count"] = 2
    return mi.load_dict(d)


SEQUENCE = [(k, s) for s in (0, 1) for k in KINDS[:5]]  # ten cameras: every kind but one, changing parameters


def test_new_cameras_compile_no_more_kernels_than_mitsubas_perspective():
    """Ten renders of one scene and film size, each camera a new scene load (the previous scene released
    first, as `lincam render` and `lincam batch` do): lincam's ``linear`` sensor over changing kinds and
    parameters needs no more distinct render kernels than Mitsuba's ``perspective`` over changing fov and
    pose. Distinct kernel hashes are counted, so the test means the same with a cold or warm kernel cache."""
    ours, theirs = set(), set()
    for i, (kind, seed) in enumerate(SEQUENCE):
        sc = load_scene("cornell-box", default_camera("cornell-box", kind, 32, 24, **({} if not seed else
                                                                                       {"extent": 1.5 + i})),
                        spp=2)
        ours.update(_render_kernels(sc, spp=2, seed=i))
        del sc
        ps = _perspective_scene(i)
        theirs.update(_render_kernels(ps, spp=2, seed=i))
        del ps
    assert len(theirs) >= 1
    assert len(ours) <= len(theirs), (len(ours), len(theirs))
    assert len(ours) == 1  # one kernel for ten cameras of five kinds: no camera number reaches the kernel


def test_moving_the_sensor_reuses_the_kernel_like_perspective():
    """One loaded scene, the camera moved ten times through `mi.traverse` (kinds change too): one kernel,
    as for Mitsuba's `perspective` moved through its `to_world` and `x_fov` parameters."""
    from renderer.plugins import set_camera

    sc = load_scene("cornell-box", default_camera("cornell-box", "pinhole", 32, 24), spp=2)
    ours, imgs = set(), []
    for kind, _ in SEQUENCE:
        set_camera(sc.sensors()[0], default_camera("cornell-box", kind, 32, 24))
        ours.update(_render_kernels(sc, imgs, spp=2, seed=0))
        imgs[-1] = np.array(imgs[-1])
    ps = _perspective_scene(0)
    params = mi.traverse(ps)
    theirs = set()
    for i in range(len(SEQUENCE)):
        params["sensor.x_fov"] = 30.0 + 3 * i
        params["sensor.to_world"] = mi.Transform4f().look_at([0.1 * (i % 3), 0.05 * i, 3.9], [0, 0, 0], [0, 1, 0])
        params.update()
        theirs.update(_render_kernels(ps, spp=2, seed=0))
    assert len(ours) <= len(theirs) and len(ours) == 1, (len(ours), len(theirs))
    # and the sensor did move: each kind sees its own image, equal to a fresh load of that camera
    assert np.abs(imgs[0] - imgs[2]).mean() > 1e-3
    fresh = load_scene("cornell-box", default_camera("cornell-box", SEQUENCE[-1][0], 32, 24), spp=2)
    np.testing.assert_allclose(np.array(mi.render(fresh, spp=2, seed=0)), imgs[-1], atol=1e-5)


def test_set_camera_refuses_another_film_size_and_other_plugins():
    from renderer.plugins import set_camera

    sc = load_scene("cornell-box", default_camera("cornell-box", "pinhole", 32, 24), spp=2)
    with pytest.raises(ValueError, match="film size 32x24, got 40x30"):
        set_camera(sc.sensors()[0], default_camera("cornell-box", "pinhole", 40, 30))
    with pytest.raises(TypeError, match="plugin `linear`"):
        set_camera(mi.load_dict({"type": "two_slit", "film": film()}), default_camera("cornell-box", "pinhole"))


def test_typed_geometry_update():
    s = mi.load_dict({"type": "two_slit", "film": film()})
    params = mi.traverse(s)
    params["slit2_point"] = mi.Vector3f(0, 0, -4)
    params.update()
    (a, b) = s.camera.slits
    # the horizontal slit (direction x) now passes through z = -4
    hor = a if abs(a[0]) > 0.9 else b
    p = np.cross(hor[:3], hor[3:]) / (hor[:3] @ hor[:3])
    assert abs(p[2] + 4) < 1e-6


def test_invalid_update_is_refused_with_the_property_named():
    s = mi.load_dict({"type": "two_slit", "film": film()})
    params = mi.traverse(s)
    params["slit2_point"] = mi.Vector3f(0, 0, -1)  # now meets slit 1
    with pytest.raises(PropertyError, match="slits meet"):
        params.update()


@pytest.mark.parametrize("kind", KINDS)
def test_ray_differentials_are_the_neighbour_pixels(kind):
    cam = make_camera(kind, 3, width=40, height=30)
    s = mi.load_dict(sensor_dict(cam))
    rng = np.random.default_rng(0)
    u = rng.uniform(0.05, 0.9, (100, 2))
    s2 = mi.Point2f(u[:, 0], u[:, 1])
    ray, _ = s.sample_ray_differential(0.0, 0.5, s2, mi.Point2f(0.5, 0.5))
    rx, _ = s.sample_ray(0.0, 0.5, mi.Point2f(u[:, 0] + 1 / 40, u[:, 1]), mi.Point2f(0.5, 0.5))
    ry, _ = s.sample_ray(0.0, 0.5, mi.Point2f(u[:, 0], u[:, 1] + 1 / 30), mi.Point2f(0.5, 0.5))
    assert ray.has_differentials
    for a, b in ((ray.o_x, rx.o), (ray.d_x, rx.d), (ray.o_y, ry.o), (ray.d_y, ry.d)):
        np.testing.assert_allclose(np.array(a), np.array(b), atol=2e-5)
    # and the main ray is the camera's ray (float32 vs float64)
    px = u * [40, 30]
    o, d = cam.rays(px)
    np.testing.assert_allclose(np.array(ray.o).T, o, atol=1e-5)
    np.testing.assert_allclose(np.array(ray.d).T, d, atol=1e-5)


def test_crop_window_pixels_are_full_film_pixels():
    cam = default_camera("checker-room", "two-slit", 64, 48)
    scene = load_scene("checker-room", cam, spp=1, crop=(20, 10, 24, 16))
    res = check_scene(scene, cam)
    assert res.pixels == 24 * 16 and res.max < 1e-3
    img = np.array(mi.render(scene))
    assert img.shape == (16, 24, 3)
    full = np.array(mi.render(load_scene("checker-room", cam, spp=64)))
    crop = np.array(mi.render(load_scene("checker-room", cam, spp=64, crop=(20, 10, 24, 16))))
    # same picture content (independent noise): block means agree
    assert abs(full[10:26, 20:44].mean() - crop.mean()) < 0.05 * crop.mean()


def test_to_world_on_top_of_the_camera():
    cam = make_camera("oblique", None, width=32, height=24, world=False)
    T = mi.ScalarTransform4f().translate([0.5, -0.2, 0.3]).rotate([0, 1, 0], 20)
    d = sensor_dict(cam)
    d["to_world"] = T
    s = mi.load_dict(d)
    wc = s.world_camera()
    px = np.array([[3.5, 4.5], [20.0, 11.0]])
    o, dirs = wc.rays(px)
    ray, _ = s.sample_ray(0.0, 0.5, mi.Point2f(px[:, 0] / 32, px[:, 1] / 24), mi.Point2f(0.5, 0.5))
    np.testing.assert_allclose(np.array(ray.o).T, o, atol=1e-5)
    np.testing.assert_allclose(np.array(ray.d).T, dirs, atol=1e-5)


def test_bad_properties_name_the_property():
    base = sensor_dict(make_camera("two-slit", None, width=8, height=8))
    d = dict(base)
    del d["retina_ex"]
    with pytest.raises(RuntimeError, match="retina_ex"):
        mi.load_dict(d)
    d = dict(base, map="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1")
    with pytest.raises(RuntimeError, match="multiple of the identity"):
        mi.load_dict(d)
    d = dict(base, map="1 2 3")
    with pytest.raises(RuntimeError, match="16 numbers"):
        mi.load_dict(d)
    d = dict(base, near_clip=-1.0)
    with pytest.raises(RuntimeError, match="near_clip"):
        mi.load_dict(d)
    with pytest.raises(RuntimeError, match="slits meet"):
        mi.load_dict({"type": "two_slit", "slit2_point": [0, 0, -1], "film": film()})
    with pytest.raises(RuntimeError, match="unreferenced|foo"):
        mi.load_dict(dict(base, foo=1.0))


def test_near_and_far_clip():
    cam = make_camera("pinhole", None, width=8, height=8)
    s = mi.load_dict(sensor_dict(cam, near_clip=0.5, far_clip=2.0))
    ray, _ = s.sample_ray(0.0, 0.5, mi.Point2f(0.5, 0.5), mi.Point2f(0.5, 0.5))
    o, d = cam.rays(np.array([[4.0, 4.0]]))
    np.testing.assert_allclose(np.array(ray.o).ravel(), o[0] + 0.5 * d[0], atol=1e-5)
    np.testing.assert_allclose(float(ray.maxt[0]), 1.5, atol=1e-6)


def test_scalar_variant_works():
    import subprocess
    import sys
    code = """
import mitsuba as mi, numpy as np, renderer
from renderer.pipeline.render import default_camera, load_scene
from renderer.pipeline.check import check_scene
renderer.set_variant('scalar_rgb')
cam = default_camera('cornell-box', 'two-slit', 12, 9)
sc = load_scene('cornell-box', cam, spp=1)
img = np.array(mi.render(sc))
print('OK', img.shape, check_scene(sc, cam).max < 1e-3)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert "OK (9, 12, 3) True" in r.stdout, r.stderr[-2000:]


def test_plugins_follow_variant_changes():
    """Registration is per variant: the variant callback registers the plugins for a new variant."""
    try:
        mi.set_variant("scalar_rgb")
        for name in TYPED_MIN:
            obj = mi.load_dict({"type": name, "film": film(), **TYPED_MIN[name]})
            assert obj.camera.width == 32
    finally:
        mi.set_variant("llvm_ad_rgb")
    assert mi.load_dict({"type": "two_slit", "film": film()}).camera.kind == "two-slit"


def test_set_camera_keeps_the_float64_camera_whose_float32_rounding_is_not_admissible():
    """A street two-slit camera 5 units out: its map rounded to float32 has a minimal polynomial of degree
    4, so the sensor must take the float64 camera from `set_camera`, also through the nested base call that
    nanobind makes into `parameters_changed` (found by the stereo tests)."""
    from renderer.plugins import set_camera
    from renderer.products.stereo import dataset as stereo

    cam0, cam1, _ = stereo.pair_cameras("street", ("two-slit", "oblique"), 48, 36, np.random.default_rng([5, 2]))
    f32 = np.array(cam0.map, dtype=np.float32).astype(np.float64)
    with pytest.raises(cameras.CameraError):  # the premise: the float32 map alone is no camera
        cameras.LinearCamera(f32, cam0.retina_origin, cam0.ex, cam0.ey, 48, 36)
    sc = load_scene("street", cam1, spp=1)
    set_camera(sc.sensors()[0], cam0)
    np.testing.assert_array_equal(sc.sensors()[0].camera.map, cam0.map)
    assert check_scene(sc, cam0).ok

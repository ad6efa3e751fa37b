"""Float32-safe sensors: rays computed at the retina and placed last, wherever the camera is."""

import subprocess
import sys

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

import cameras
import renderer
from renderer.pipeline.check import U32, check_scene, float32_bound
from renderer.plugins import sensor_dict

KINDS = cameras.VIEW_KINDS


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def _rect(centre, u, v):
    n = np.cross(u, v)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = u, v, n / np.linalg.norm(n), centre
    return {"type": "rectangle", "to_world": mi.ScalarTransform4f(T.tolist()),
            "bsdf": {"type": "diffuse"}}


def box_scene(camera: cameras.LinearCamera, s: float = 1.0, shift=(0.0, 0.0, 0.0), sensor=None) -> object:
    """The Cornell box's walls and a block, in its own units (0..556) times ``s``, moved by ``shift``, seen
    by ``camera`` (or by the ``sensor`` dict)."""
    sh = np.asarray(shift, dtype=float)

    def r(c, u, v):
        return _rect(np.asarray(c) * s + sh, np.asarray(u) * s, np.asarray(v) * s)

    block = np.eye(4)
    block[:3, :3] *= 82.5 * s
    block[:3, 3] = np.array([185, 82.5, 169]) * s + sh
    return mi.load_dict({
        "type": "scene", "integrator": {"type": "path"},
        "floor": r([278, 0, 280], [278, 0, 0], [0, 0, -280]),
        "ceiling": r([278, 548.8, 280], [278, 0, 0], [0, 0, 280]),
        "back": r([278, 274.4, 559.2], [-278, 0, 0], [0, 274.4, 0]),
        "left": r([556, 274.4, 280], [0, 0, 280], [0, 274.4, 0]),
        "right": r([0, 274.4, 280], [0, 0, -280], [0, 274.4, 0]),
        "block": {"type": "cube", "to_world": mi.ScalarTransform4f(block.tolist())},
        "sensor": sensor if sensor is not None else sensor_dict(camera, spp=1)})


def cbox_camera(kind: str, s: float = 1.0, size: int = 96) -> cameras.LinearCamera:
    return cameras.look_at(kind, np.array([278, 273, -800.0]) * s, np.array([278, 273, 0.0]) * s, fov=39.3,
                           width=size, height=size)


@pytest.mark.parametrize("kind", KINDS)
def test_camera_file_800_units_away_within_1e_3_px(kind):
    """The issue's case: a world-space camera file (look_at: small retina) at the Cornell box's eye, 800 units
    from the origin, on a scene in the box's own units. Was 6.9e-3 px for the pinhole (float32 world rays)."""
    cam = cbox_camera(kind)
    res = check_scene(box_scene(cam), cam)
    assert res.hits > 0.2 * cam.width * cam.height, res.row()
    assert res.max < 1e-4, res.row()  # far inside 1e-3: float32 rounding of ~1000-unit positions
    assert res.max <= res.bound, res.row()


@pytest.mark.parametrize("kind", ["pinhole", "two-slit", "oblique"])
def test_error_does_not_depend_on_the_scale_of_the_scene(kind):
    """The same picture in units 1e-2 ... 1e2 times larger: the same error (to float32 noise)."""
    errs = []
    for s in (1e-2, 1.0, 1e2):
        cam = cbox_camera(kind, s)
        errs.append(check_scene(box_scene(cam, s), cam).max)
    assert max(errs) < 1e-4 and max(errs) < 5 * min(errs), errs


@pytest.mark.parametrize("kind", ["pinhole", "two-slit", "pencil"])
def test_moved_away_the_error_follows_the_float32_bound(kind):
    """A 5.6-unit box moved ever farther from the origin: the error grows like 6e-8 x distance x
    magnification, stays under the bound, and under 1e-3 px while that is what float32 allows."""
    for d in (10.0, 300.0, 3000.0):
        shift = np.array([0.6, 0.48, -0.64]) * d - np.array([278, 273, -800.0]) * 0.01
        cam = cameras.look_at(kind, np.array([278, 273, -800.0]) * 0.01 + shift,
                              np.array([278, 273, 0.0]) * 0.01 + shift, fov=39.3, width=96, height=96)
        res = check_scene(box_scene(cam, 0.01, shift), cam)
        assert res.max <= res.bound, (d, res.row())
        if res.bound < 5e-4:
            assert res.max < 1e-3, (d, res.row())


def test_same_camera_as_file_and_as_local_plus_to_world():
    """A camera file (world map) and the same camera given locally with ``to_world``: same precision."""
    cam = cbox_camera("two-slit")
    F = cam.retina_frame
    local = cam.transformed(np.linalg.inv(F))
    d = sensor_dict(local, spp=1)
    d["to_world"] = mi.ScalarTransform4f(F.tolist())
    scene_a, scene_b = box_scene(cam), box_scene(cam, sensor=d)
    world = scene_b.sensors()[0].world_camera()
    np.testing.assert_allclose(world.map / np.abs(world.map).max(), cam.map / np.abs(cam.map).max(), atol=1e-6)
    ra, rb = check_scene(scene_a, cam), check_scene(scene_b, cam)
    assert ra.max < 1e-4 and rb.max < 1e-4, (ra.row(), rb.row())


def test_bound_formula_on_a_simple_case():
    """Pinhole, point on the axis at depth z from the centre: |J| = f / z (px per unit), |p| and |y| known."""
    cam = cameras.look_at("pinhole", [0, 0, 0], [0, 0, 1], fov=90, width=100, height=100)
    p = np.array([[0.0, 0.0, 9.0]])  # centre at z = -1: depth 10, f = 50 px
    want = U32 * (2 * (9.0 + np.linalg.norm(cam.retina_points(cam.project(p)))) * 50 / 10 + 200)
    assert float32_bound(cam, p) == pytest.approx(want, rel=1e-4)


def test_far_camera_does_not_compile_a_new_kernel():
    """Moving to a camera 1e4 units away only changes opaque values: the kernel is reused."""
    near = cbox_camera("two-slit", 1.0, 32)
    far = cameras.look_at("two-slit", [1e4, 2e3, -5e3], [1e4, 2e3, 0], fov=39.3, width=32, height=32)
    mi.render(box_scene(near), spp=1)
    scene = box_scene(far)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()
    mi.render(scene, spp=1)
    hist = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert hist and all(k.get("cache_hit") for k in hist)


def test_parameter_update_keeps_float64_geometry():
    """Changing near_clip through traverse must not round the camera to the float32 parameters."""
    cam = cbox_camera("pencil")
    scene = box_scene(cam)
    before = check_scene(scene, cam).max
    params = mi.traverse(scene)
    params["sensor.near_clip"] = 1e-3
    params.update()
    np.testing.assert_array_equal(scene.sensors()[0].camera.map, cam.map)
    after = check_scene(scene, cam).max
    assert after < 1e-4 and after < 3 * before + 1e-5


def test_cli_check_says_when_the_tolerance_is_below_float32(tmp_path):
    """`lincam check --tol` below the float32 bound: the output says so (and the check can fail)."""
    cam = cameras.look_at("pinhole", [0, 0.8, 3.5], [0, 0.8, 0], fov=40, width=40, height=30)
    p = tmp_path / "cam.json"
    cameras.save_camera(cam, str(p))
    out = subprocess.run([sys.executable, "-m", "renderer.cli", "check", "cornell-box", "--camera", str(p),
                          "--tol", "1e-9"], capture_output=True, text=True, timeout=300)
    assert "float32 error scale" in out.stdout and "below what float32 can give" in out.stdout, out.stdout + out.stderr
    ok = subprocess.run([sys.executable, "-m", "renderer.cli", "check", "cornell-box", "--camera", str(p)],
                        capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0 and "below what float32" not in ok.stdout, ok.stdout + ok.stderr


def test_map_written_through_traverse_is_read_with_float32_rounding():
    """A map set through `mi.traverse` arrives rounded to float32: near the origin it is still classified
    (its rounding is part of the tolerance); 800 units away float32 cannot hold a two-slit map with 1-unit
    slits (uncertain to ~60 %) and it is refused, saying why; `set_camera` hands the sensor the float64
    camera itself and works there."""
    from renderer.plugins import set_camera

    def write(scene, cam):
        params = mi.traverse(scene)
        params["sensor.map"] = mi.Matrix4f(cam.map.tolist())
        params["sensor.retina_origin"] = mi.Point3f(*cam.retina_origin.tolist())
        params["sensor.retina_ex"] = mi.Vector3f(*cam.ex.tolist())
        params["sensor.retina_ey"] = mi.Vector3f(*cam.ey.tolist())
        params.update()

    near = cameras.look_at("two-slit", [0.5, 0.3, -3], [0, 0, 0], fov=39.3, width=32, height=32)
    scene = box_scene(cbox_camera("pinhole", 1.0, 32))
    write(scene, near)
    assert scene.sensors()[0].camera.type == "two-slit"
    far = cbox_camera("two-slit", 1.0, 32)
    with pytest.raises(ValueError, match="float32 \\(7 digits\\)"):
        write(scene, far)
    set_camera(scene.sensors()[0], far)
    np.testing.assert_array_equal(scene.sensors()[0].camera.map, far.map)
    assert check_scene(scene, far).max < 1e-4

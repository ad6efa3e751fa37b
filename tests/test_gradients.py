"""Gradients: camera parameters through `direct_camera_ad`, scene parameters through `prb` with our sensors."""

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

import cameras
import renderer


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def plane_scene(integrator, kind="two-slit"):
    cam = cameras.look_at(kind, [0.3, 0.2, 3], [0, 0, 0], width=32, height=24, fov=30)
    return mi.load_dict({
        "type": "scene", "integrator": integrator,
        "plane": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale([10, 10, 1]),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.6, 0.7]}}},
        "light": {"type": "point", "position": [0.2, -0.1, 1.0], "intensity": {"type": "rgb", "value": [3.0] * 3}},
        "sensor": renderer.sensor_dict(cam, spp=16)})


def loss(scene, params):
    return dr.mean(mi.render(scene, params, spp=16, seed=0), axis=None)


@pytest.mark.parametrize("kind", ["two-slit", "pencil", "oblique"])
@pytest.mark.parametrize("key", ["sensor.retina_origin", "sensor.retina_ex"])
def test_camera_gradient_matches_finite_differences(kind, key):
    scene = plane_scene({"type": "direct_camera_ad"}, kind)
    params = mi.traverse(scene)
    v0 = np.array(params[key], dtype=np.float64).ravel()
    h = 1e-3 if key.endswith("origin") else 1e-5
    fd = []
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        vals = []
        for s in (1, -1):
            params[key] = type(params[key])(*(v0 + s * e).tolist())
            params.update()
            vals.append(float(np.array(loss(scene, params)).ravel()[0]))
        fd.append((vals[0] - vals[1]) / (2 * h))
    params[key] = type(params[key])(*v0.tolist())
    params.update()
    dr.enable_grad(params[key])
    params.update()
    dr.backward(loss(scene, params))
    g = np.array(dr.grad(params[key])).ravel()
    fd = np.array(fd)
    assert np.linalg.norm(fd) > 1e-3
    np.testing.assert_allclose(g, fd, rtol=0.02, atol=0.02 * np.abs(fd).max())


def test_prb_detaches_camera_rays_but_differentiates_the_scene():
    """Mitsuba's prb: scene-parameter gradients through a lincam sensor match finite differences."""
    scene = plane_scene({"type": "prb", "max_depth": 2})
    params = mi.traverse(scene)
    key = "plane.bsdf.reflectance.value"
    v0 = np.array(params[key], dtype=np.float64).ravel()
    h = 1e-2
    vals = []
    for s in (1, -1):
        params[key] = mi.Color3f(*(v0 + s * h).tolist())
        params.update()
        vals.append(float(np.array(loss(scene, params)).ravel()[0]))
    fd = (vals[0] - vals[1]) / (2 * h)
    params[key] = mi.Color3f(*v0.tolist())
    params.update()
    dr.enable_grad(params[key])
    params.update()
    dr.backward(loss(scene, params))
    g = np.array(dr.grad(params[key])).ravel().sum()
    np.testing.assert_allclose(g, fd, rtol=0.02)

"""Proof that images are right: reprojection per pixel, marker centroids, pinhole equivalence, light tracing,
render regressions against stored mean/variance references."""

import json
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest
from scipy import ndimage

import cameras
import renderer
import scenes
from renderer.pipeline.check import check_scene
from renderer.pipeline.render import default_camera, film_channels, load_scene, scene_dict
from renderer.products.regression.compare import Image, compare, load_image
from renderer.products.regression.suite import Case, load_suite, render_case

REFS = Path(__file__).parent / "references"


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def render_rgb(scene, cam, spp, seed=0, **kw):
    sc = load_scene(scene, cam, spp=spp, seed=seed, **kw)
    mi.render(sc, spp=spp, seed=seed)
    return film_channels(sc.sensors()[0].film())


@pytest.mark.parametrize("scene", scenes.names())
@pytest.mark.parametrize("kind", cameras.VIEW_KINDS)
def test_reprojection_every_pixel(scene, kind):
    """1. Each pixel-centre ray's hit point projects back onto that pixel centre (float32 rendering)."""
    cam = default_camera(scene, kind, 64, 48)
    res = check_scene(load_scene(scene, cam, spp=1), cam)
    assert res.hits >= 6, res.row()
    assert res.max <= 1e-3, res.row()


@pytest.mark.parametrize("kind", cameras.VIEW_KINDS)
def test_marker_centroids(kind):
    """2. Centroid of each isolated rendered marker vs the direct projection of its centre <= 0.05 px.

    512x384, 64 spp stratified (multijitter), box filter: the centroid estimator's own noise and
    pixel-locking bias stay near 0.03 px at this blob size (measured: 0.013-0.033 px max).
    """
    sc = scenes.get("markers")
    cam = default_camera("markers", kind, 512, 384)
    img = render_rgb("markers", cam, 64, rfilter={"type": "box"}, sampler="multijitter")["rgb"].mean(axis=2)
    lab, n = ndimage.label(img > 1e-4)
    cents = np.array(ndimage.center_of_mass(img, lab, range(1, n + 1)))[:, ::-1] + 0.5  # (x, y) + pixel centre
    proj = cam.project(sc.points)
    m = 8
    inside = cam.visible(sc.points) & (proj[:, 0] > m) & (proj[:, 1] > m) & (proj[:, 0] < cam.width - m) & \
        (proj[:, 1] < cam.height - m)
    p = proj[inside]
    at = lab[p[:, 1].astype(int), p[:, 0].astype(int)]
    isolated = np.array([a > 0 and np.sum(at == a) == 1 for a in at])
    assert isolated.sum() >= 30, f"only {isolated.sum()} isolated markers"
    err = np.linalg.norm(cents[at[isolated] - 1] - p[isolated], axis=1)
    assert err.max() <= 0.05, np.sort(err)[-5:]


@pytest.mark.parametrize("fov_axis", ["x", "diagonal"])
def test_pinhole_equals_mitsuba_perspective(fov_axis):
    """3. linear_pinhole with perspective's parameters renders perspective's image (same seed)."""
    W, H = 96, 72
    T = mi.ScalarTransform4f().look_at([0.3, 0.2, 3.9], [0, 0, 0], [0, 1, 0])
    common = {"to_world": T, "fov": 39.3, "fov_axis": fov_axis, "film": {"type": "hdrfilm", "width": W, "height": H},
              "sampler": {"type": "independent", "sample_count": 16}}
    ims = []
    for typ in ("perspective", "linear_pinhole"):
        sd = mi.cornell_box()
        sd["sensor"] = dict(common, type=typ)
        ims.append(np.array(mi.render(mi.load_dict(sd), seed=3)))
    a, b = ims
    diff = np.abs(a - b)
    assert diff.max() <= 1e-4 * a.mean() * 10, diff.max() / a.mean()  # measured: 8.7e-6 (x), 1.0e-5 (diagonal)
    # and the world-space `linear` sensor of cameras.from_perspective: same picture to float32 rounding
    cam = cameras.from_perspective(np.array(T.matrix), 39.3, W, H, fov_axis=fov_axis)
    sd = mi.cornell_box()
    sd["sensor"] = renderer.sensor_dict(cam, spp=16, film={"component_format": "float16"})
    c = np.array(mi.render(mi.load_dict(sd), seed=3))
    d2 = np.abs(a - c)
    assert d2.mean() <= 2e-4 * a.mean() and np.percentile(d2, 99) <= 1e-3 * a.mean()


@pytest.mark.parametrize("kind", ["two-slit", "pencil", "oblique"])
def test_light_tracer_agrees_with_path_tracer(kind):
    """ptracer through sample_direction (closed-form projection and |det J_perp|) vs path through rays."""
    cam = default_camera("cornell-box", kind, 48, 36)
    out = {}
    for integ in ("path", "ptracer"):
        d = scene_dict("cornell-box", cam, spp=512, seed=1, integrator={"type": integ, "max_depth": 6},
                       rfilter={"type": "box"})
        sc = mi.load_dict(d)
        mi.render(sc, spp=512, seed=1)
        out[integ] = film_channels(sc.sensors()[0].film())["rgb"]
    a, b = out["path"], out["ptracer"]
    assert abs(b.mean() / a.mean() - 1) < 0.03, (a.mean(), b.mean())

    def blocks(x):
        return x.reshape(6, 6, 8, 6, 3).mean(axis=(1, 3))

    A, B = blocks(a), blocks(b)
    lit = A > 0.02
    rel = np.abs(A - B)[lit] / A[lit]
    assert np.percentile(rel, 90) < 0.04 and np.median(rel) < 0.015, (np.median(rel), np.percentile(rel, 90))


def test_sample_direction_matches_ray_geometry():
    """For scene points, sample_direction returns their pixel and a retina point on their ray."""
    cam = default_camera("cornell-box", "oblique", 40, 30)
    sensor = load_scene("cornell-box", cam, spp=1).sensors()[0]
    px = np.random.default_rng(0).uniform([1, 1], [39, 29], (50, 2))
    o, d = cam.rays(px)
    X = o + 2.5 * d
    it = mi.Interaction3f()
    it.p = mi.Point3f(X[:, 0], X[:, 1], X[:, 2])
    ds, w = sensor.sample_direction(it, mi.Point2f(0.5, 0.5))
    np.testing.assert_allclose(np.array(ds.uv).T, px, atol=2e-3)
    np.testing.assert_allclose(np.array(ds.p).T, o, atol=1e-4)
    np.testing.assert_allclose(np.array(ds.dist), 2.5, atol=1e-4)
    assert np.all(np.array(w)[0] > 0)
    # behind the retina: no connection
    it.p = mi.Point3f(*(o[0] - 1.0 * d[0]).tolist())
    _, w = sensor.sample_direction(it, mi.Point2f(0.5, 0.5))
    assert float(np.array(w)[0, 0]) == 0.0


def test_pinhole_importance_equals_perspective():
    """docs/camera-model.md section 8: for a pinhole |det J_perp| is perspective's 1 / (A cos^3 theta dist^2)."""
    W, H = 64, 48
    T = mi.ScalarTransform4f().look_at([0.0, 0.0, 3.9], [0, 0, 0], [0, 1, 0])
    base = {"to_world": T, "fov": 40.0, "film": {"type": "hdrfilm", "width": W, "height": H}}
    persp = mi.load_dict(dict(base, type="perspective"))
    ours = mi.load_dict(dict(base, type="linear_pinhole"))
    rng = np.random.default_rng(2)
    X = np.c_[rng.uniform(-0.8, 0.8, 40), rng.uniform(-0.6, 0.6, 40), rng.uniform(-1, 1, 40)]
    it = mi.Interaction3f()
    it.p = mi.Point3f(X[:, 0], X[:, 1], X[:, 2])
    d1, w1 = persp.sample_direction(it, mi.Point2f(0.5, 0.5))
    d2, w2 = ours.sample_direction(it, mi.Point2f(0.5, 0.5))
    np.testing.assert_allclose(np.array(d2.uv), np.array(d1.uv), atol=1e-3)
    np.testing.assert_allclose(np.array(w2), np.array(w1), rtol=1e-4)


def test_aov_depth_and_position():
    cam = default_camera("checker-room", "two-slit", 48, 36)
    ch = render_rgb("checker-room", cam, 1, aovs=("depth", "position", "normal"), rfilter={"type": "box"})
    assert ch["depth"].shape == (36, 48) and ch["position"].shape == (36, 48, 3) and ch["normal"].shape == (36, 48, 3)
    jj, ii = np.mgrid[0:36, 0:48]
    px = np.stack([ii.ravel() + 0.5, jj.ravel() + 0.5], axis=1)
    o, _ = cam.rays(px)
    dist = np.linalg.norm(ch["position"].reshape(-1, 3) - o, axis=1)
    # depth is the distance along the ray from the retina; the sample jitter within a pixel moves it a little
    rel = np.abs(dist - ch["depth"].ravel()) / dist
    assert np.median(rel) < 0.02
    # and the position projects back into its pixel
    back = cam.project(ch["position"].reshape(-1, 3))
    assert np.median(np.abs(back - px)) < 0.5


SUITE = load_suite(REFS / "suite.toml")


@pytest.mark.parametrize("case", SUITE, ids=[c.name for c in SUITE])
def test_render_regression(case, lincam_image_regression):
    """4. the pooled z-test (the default) against tests/references via the lincam pytest plugin."""
    ref = load_image(case.reference)
    # the same camera (to rounding: the constructors build maps in a local frame, see docs/precision.md)
    np.testing.assert_allclose(json.loads(ref.meta["camera"])["map"], case.camera_object().to_dict()["map"],
                               rtol=1e-12, atol=1e-12, err_msg="reference of another camera")
    # the suite's reference, given relative to this test file (the plugin resolves it next to the test)
    lincam_image_regression(case.scene, case.camera, case.reference.relative_to(Path(__file__).parent),
                            **{k: case.settings[k] for k in ("spp", "ref_spp", "width", "height", "alpha")})


def test_render_regression_detects_a_moved_camera():
    case = next(c for c in SUITE if c.camera == "orthographic")
    ref = load_image(case.reference)
    cam = case.camera_object()
    T = np.eye(4)
    T[0, 3] = 0.5 * np.linalg.norm(cam.ex)  # half a pixel sideways
    moved = Case("moved", case.scene, cam.transformed(T), case.reference, case.settings)
    res, _ = compare(Image(render_case(moved)), ref, spp=case.settings["spp"])
    assert not res.same, res.summary()


@pytest.mark.parametrize("integrator", [{"type": "path", "max_depth": 6}, {"type": "volpath", "max_depth": 6},
                                        {"type": "direct"}, {"type": "ptracer", "max_depth": 6}])
def test_integrators_agree_on_the_image_mean(integrator):
    """path, volpath, ptracer (and direct, less light) all render through the two-slit sensor."""
    cam = default_camera("cornell-box", "two-slit", 32, 24)
    means = {}
    for integ in ({"type": "path", "max_depth": 6}, integrator):
        d = scene_dict("cornell-box", cam, spp=256, seed=2, integrator=integ, rfilter={"type": "box"})
        sc = mi.load_dict(d)
        means[integ["type"]] = float(np.array(mi.render(sc, spp=256, seed=2)).mean())
    ref, got = means["path"], means[integrator["type"]]
    if integrator["type"] == "direct":
        assert 0.3 * ref < got < ref  # direct light only
    else:
        assert abs(got / ref - 1) < 0.03, means

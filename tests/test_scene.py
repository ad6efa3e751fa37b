"""The scene object (issue 25): a scene resolved once into one interface, for standard scenes, ``random:SEED``,
``mi.load_dict`` dicts and Mitsuba XML files alike."""

from __future__ import annotations

import numpy as np
import pytest
from user_scenes import EYE, write_room

import cameras
import renderer
import scenes
from renderer.errors import RendererError, UnknownSceneError
from renderer.pipeline.render import RenderSettings, render
from renderer.pipeline.scene import (
    DictScene,
    RandomScene,
    SceneSource,
    StandardScene,
    XmlScene,
    resolve_scene,
)


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    renderer.set_variant("llvm_ad_rgb")


@pytest.fixture(scope="module")
def room(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201 - the scene file's path
    # the room's sensor: perspective, 24x24 film, a stratified sampler of $spp = 5 samples, a box filter
    return write_room(tmp_path_factory.mktemp("room"), spp=5, res=24)


def test_each_source_resolves_to_its_implementation(room) -> None:
    assert type(resolve_scene("cornell-box")) is StandardScene
    r = resolve_scene("random:05")
    assert isinstance(r, RandomScene) and r.seed == 5 and r.name == "random:05"  # the name as written is recorded
    x = resolve_scene(room, sensor_index=0, params={"spp": "7"})
    assert isinstance(x, XmlScene) and x.name == str(room) and x.params == {"spp": "7"}
    assert resolve_scene(x) is x  # a resolved scene passes through: every function may take either
    with pytest.raises(RendererError, match="DictScene"):
        resolve_scene({"type": "scene"})
    with pytest.raises(RendererError, match="`scene`: expected a scene name.*got int"):
        resolve_scene(3)


def test_a_standard_scene_brings_lincam_settings() -> None:
    sc = resolve_scene("markers")
    st = sc.settings()
    assert (st.rfilter, st.sampler, st.sampler_seed, st.spp) == ("box", "independent", None, None)
    assert sc.default_spp(64) == 64 and sc.sample_count() == 16 and sc.sample_count(3) == 3
    assert sc.unit == 1.0 and sc.sensor_view is None and sc.file is None and sc.camera_note("pinhole") is None
    assert sc.viewpoint() is scenes.get("markers")
    sc.check()  # exists: nothing raised
    cam = sc.default_camera("pinhole")
    assert (cam.width, cam.height) == (320, 240)  # lincam's default size for a kind
    assert (sc.default_camera("pinhole", 100).width, sc.default_camera("pinhole", 100).height) == (100, 75)


def test_an_xml_scene_brings_its_own_settings_and_view(room) -> None:
    sc = resolve_scene(room)
    st = sc.settings()
    assert (st.rfilter, st.sampler, st.sampler_seed, st.spp) == ("box", "stratified", 0, 5)
    assert sc.default_spp(64) is None and sc.sample_count() == 5 and sc.sample_count(2) == 2
    assert resolve_scene(room, params={"spp": "7"}).sample_count() == 7  # the $spp substitution reaches the sampler
    assert sc.file == room and sc.slug == "scene" and sc.label == "scene.xml"
    view = sc.sensor_view
    np.testing.assert_allclose(view.eye, EYE, atol=1e-9)  # the file's lookat origin
    assert sc.unit == view.depth[1] / 4.0
    np.testing.assert_allclose(sc.viewpoint().eye, EYE, atol=1e-9)
    assert sc.viewpoint().eye_region is None  # a file says nothing about where else to look from
    cam = sc.default_camera("pinhole")
    assert (cam.width, cam.height) == (24, 24)  # the film's size
    assert "matched to sensor 0 (perspective, 24x24)" in sc.camera_note("pinhole")


def test_a_missing_scene_file_is_refused_in_one_line_when_checked(tmp_path) -> None:
    sc = resolve_scene(tmp_path / "nope.xml")  # nothing read yet
    with pytest.raises(UnknownSceneError, match="no such file"):
        sc.check()
    with pytest.raises(UnknownSceneError, match="not a regular file"):
        resolve_scene(tmp_path).check()
    with pytest.raises(UnknownSceneError, match="no such file"):
        sc.viewpoint()


def test_look_at_puts_the_camera_in_the_scenes_units(room) -> None:
    """The pinhole ``look_at`` makes has its centre 1 unit behind the retina (cameras.look_at); a scene file's
    unit is a quarter of the viewing distance, so from 8 units away the centre sits 2 units behind it."""
    eye, target = np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, -5.0])

    def behind(cam: cameras.LinearCamera) -> float:
        c = cam.centre[:3] / cam.centre[3]
        return float(np.linalg.norm(cam.retina_origin + 0.5 * cam.width * cam.ex + 0.5 * cam.height * cam.ey - c))

    kw = {"fov": 40.0, "width": 32, "height": 24}
    assert behind(resolve_scene("cornell-box").look_at("pinhole", eye, target, (0, 1, 0), **kw)) == \
        pytest.approx(1.0, rel=1e-9)
    assert behind(resolve_scene(room).look_at("pinhole", eye, target, (0, 1, 0), **kw)) == \
        pytest.approx(2.0, rel=1e-9)


def test_a_dict_scene_renders_as_the_standard_scene_of_the_same_dict() -> None:
    """The same dict and viewpoint as the standard Cornell box: the same camera and, at one seed, the same image
    (bit for bit: the same scene dict is loaded)."""
    sc = scenes.get("cornell-box")
    d = dict(sc.build(), sensor={"type": "perspective"})  # a sensor in the dict is dropped
    ds = DictScene(d, eye=sc.eye, target=sc.target, up=sc.up, fov=sc.fov, name="my-box")
    assert isinstance(ds, SceneSource) and ds.name == "my-box"
    cam = ds.default_camera("two-slit", 16, 12)
    assert cam.to_dict() == resolve_scene("cornell-box").default_camera("two-slit", 16, 12).to_dict()
    a = render(ds, cam, spp=2, seed=3, progress=False)
    b = render("cornell-box", cam, spp=2, seed=3, progress=False)
    assert np.array_equal(a.rgb, b.rgb)
    assert a.settings["scene"] == "my-box" and b.settings["scene"] == "cornell-box"
    with pytest.raises(RendererError, match="`scene`: expected a mi.load_dict dict of type 'scene', got 'shape'"):
        DictScene({"type": "shape"}, eye=(0, 0, 1), target=(0, 0, 0))
    with pytest.raises(RendererError, match="`eye`: expected 3 finite numbers"):
        DictScene({"type": "scene"}, eye=(0, 0), target=(0, 0, 0))


def test_load_wraps_the_scenes_own_integrator() -> None:
    cam = resolve_scene("cornell-box").default_camera("pinhole", 8, 6)
    _, used = resolve_scene("cornell-box").load(cam, spp=1, wrap_integrator={"type": "moment"})
    # cornell-box: mi.cornell_box()'s integrator, a path tracer of max_depth 8
    assert used["integrator"] == {"type": "moment", "integrator": {"type": "path", "max_depth": 8}}
    assert used["spp"] == 1 and used["sampler"]["type"] == "independent" and used["film"]["rfilter"] == {"type": "box"}


def test_render_settings_are_validated_once_and_write_the_header() -> None:
    with pytest.raises(RendererError, match="`spp`: expected a positive number of samples per pixel, got 0"):
        RenderSettings(spp=0)
    with pytest.raises(RendererError, match="`aov`: unknown AOV 'nope'"):
        RenderSettings(aovs=("depth", "nope"))
    with pytest.raises(RendererError, match="`passes`: expected a positive number of sample passes, got 0"):
        RenderSettings(passes=0)
    rs = RenderSettings(spp=4, seed=2, aovs=["depth"], crop=(1, 2, 3, 4))
    assert rs.aovs == ("depth",)  # stored as a tuple: the settings are frozen
    h = rs.header(resolve_scene("markers"), 4, "llvm_ad_rgb", {"spp": 99, "film": {"type": "hdrfilm"}})
    assert h == {"scene": "markers", "spp": 4, "seed": 2, "variant": "llvm_ad_rgb", "aovs": ["depth"],
                 "crop": [1, 2, 3, 4], "lincam": cameras.__version__, "film": {"type": "hdrfilm"}}


def test_aovs_and_a_wrapping_integrator_are_refused_together() -> None:
    cam = resolve_scene("markers").default_camera("pinhole", 8, 6)
    with pytest.raises(RendererError, match="`wrap_integrator`: 'moment' and AOVs both wrap the integrator"):
        resolve_scene("markers").load(cam, spp=1, aovs=("depth",), wrap_integrator={"type": "moment"})

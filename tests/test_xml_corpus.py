"""The XML scene corpus (``xml_corpus.py``): every scene loads as Mitsuba loads it, renders with every camera
kind, passes ``check`` at its own film size, and the camera matched to its sensor renders Mitsuba's own image.

What the corpus uses: ``<path>``, nested ``<include>``, ``<default>``/``$param``, ``<ref>``, shapegroup /
instance, OBJ / PLY / ``.serialized`` meshes, a bitmap texture, environment maps, several sensors, a sensor
without a film, near/far clips that cut the scene, luminance / rgba / xyz films, a radiancemeter and lincam's
own ``two_slit`` and ``linear_pinhole`` sensors, the light tracer, a scene 1e5 units from the origin.
"""

from __future__ import annotations

import json
import re

import mitsuba as mi
import numpy as np
import pytest
from conftest import one_line_error
from xml_corpus import FAR, MATCHED_KIND, SENSORS, write_corpus, write_far

import cameras
import renderer
from renderer.cli import main
from renderer.pipeline.check import cast_pixel_centres, check_scene
from renderer.pipeline.imageio import read_exr
from renderer.pipeline.render import default_camera, load_scene, render

KINDS = cameras.VIEW_KINDS
#: (scene, sensor index) of every sensor a camera kind can be matched to (the radiancemeter cannot).
VIEWS = [(n, i) for n, types in SENSORS.items() for i, t in enumerate(types) if t != "radiancemeter" and n != "far"]
#: The one sensor that is slow at its own size: the studio's filmless orthographic one (Mitsuba's 768x576).
BIG = ("studio", 1)


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    return write_corpus(tmp_path_factory.mktemp("corpus"))


def psnr(ref, img):
    """PSNR in dB with the reference's peak (the convention of the issue's 70-178 dB measurements)."""
    mse = float(np.mean((np.asarray(ref, np.float64) - np.asarray(img, np.float64)) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(float(np.abs(ref).max()) ** 2 / mse)


def mitsuba_render(path, sensor, seed, spp=None):
    """``mi.render`` of the unmodified scene (a path tracer when the scene names no integrator, as lincam)."""
    sc = mi.load_file(str(path))
    integ = sc.integrator() or mi.load_dict({"type": "path"})
    img = np.array(mi.render(sc, sensor=sensor, seed=seed, spp=spp or 0, integrator=integ), dtype=np.float64)
    return img if img.ndim == 3 else img[:, :, None]


# ------------------------------------------------------------------ Mitsuba's reading of the corpus
def test_mitsuba_loads_every_corpus_scene(corpus):
    """The corpus is valid Mitsuba: each scene loads with ``mi.load_file``, with its sensors in the listed order;
    the serialized wedge (6 vertices, 8 triangles, written by the tests) and both instances are there."""
    for name, path in corpus.items():
        sc = mi.load_file(str(path))
        assert len(sc.sensors()) == len(SENSORS[name]), name
    studio = mi.load_file(str(corpus["studio"]))
    assert any(s.is_mesh() and s.vertex_count() == 6 and s.face_count() == 8 for s in studio.shapes())
    assert sum("Instance" in str(s) for s in studio.shapes()) == 2
    assert tuple(studio.sensors()[1].film().size()) == (768, 576)  # no film: Mitsuba's default hdrfilm


def test_path_folders_are_used(corpus, tmp_path, capsys):
    """Without its `<path value="../../common"/>` the studio's meshes are not found, by Mitsuba nor lincam: the
    folder is what makes the scene load (it was ignored: exit 2, "file not found")."""
    text = corpus["studio"].read_text()
    bare = corpus["studio"].with_name("nopath.xml")
    bare.write_text(text.replace('<path value="../../common"/>', ""))
    files = r"(checker\.png|sky\.exr|block\.obj|ball\.ply|wedge\.serialized)"
    with pytest.raises(RuntimeError, match=files):
        mi.load_file(str(bare))
    msg = one_line_error(capsys, ["render", bare, "--camera", "pinhole", "--out", tmp_path / "x.exr"])
    assert re.search(files, msg) and "cannot load" in msg and not (tmp_path / "x.exr").exists()
    assert main(["render", str(corpus["studio"]), "--camera", "pinhole", "--out", str(tmp_path / "y.exr"),
                 "--quiet"]) == 0


# ------------------------------------------------------------------ the proof at the scene's own size
def _check_params():
    out = []
    for scene, i in VIEWS:
        for kind in KINDS:
            slow = (scene, i) == BIG and kind != MATCHED_KIND[SENSORS[scene][i]]
            out.append(pytest.param(scene, i, kind, marks=[pytest.mark.slow] if slow else [],
                                    id=f"{scene}-{i}-{kind}"))
    return out


@pytest.mark.parametrize("scene, index, kind", _check_params())
def test_check_passes_at_the_scenes_own_size(corpus, scene, index, kind):
    """Every kind matched to every sensor, at the sensor's own film size: the reprojection of the ray's own
    point at the hit is within 1e-3 px and within the float32 bound the check prints."""
    path = corpus[scene]
    size = tuple(mi.load_file(str(path)).sensors()[index].film().size())
    cam = default_camera(str(path), kind, None, None, sensor_index=index)
    assert (cam.width, cam.height) == size
    res = check_scene(load_scene(str(path), cam, spp=1, sensor_index=index), cam)
    assert res.hits >= 0.03 * res.pixels, res.row()
    assert res.ok and res.max <= res.bound, res.row()


def test_check_on_the_command_line(corpus, capsys):
    rc = main(["check", str(corpus["studio"]), "--camera", "two-slit"])
    out = capsys.readouterr().out
    assert rc == 0 and " ok " in out and "float32 error scale" in out, out


@pytest.mark.parametrize("kind", KINDS)
def test_a_wrong_camera_still_fails(corpus, kind):
    """The proof measures the camera: the sensor of a camera whose retina is moved by 0.01 px, or whose map is
    conjugated by ``I + 1e-6 R`` (|R| = 1: the camera's geometry moved by about 1e-6 of the scene's size),
    fails the check of the right camera, while the right camera passes (both directions)."""
    path = str(corpus["studio"])
    cam = default_camera(path, kind, None, None)
    right = check_scene(load_scene(path, cam, spp=1), cam)
    assert right.ok, right.row()
    moved = cameras.LinearCamera(cam.map, cam.retina_origin + 0.01 * cam.ex, cam.ex, cam.ey, cam.width, cam.height)
    res = check_scene(load_scene(path, moved, spp=1), cam)
    assert not res.ok and res.max > 9e-3, res.row()
    R = np.random.default_rng(11).standard_normal((4, 4))
    T = np.eye(4) + 1e-6 * R / np.linalg.norm(R, 2)
    bent = cameras.LinearCamera(T @ cam.map @ np.linalg.inv(T), cam.retina_origin, cam.ex, cam.ey, cam.width,
                                cam.height)
    res = check_scene(load_scene(path, bent, spp=1), cam)
    assert not res.ok and res.above_float32, res.row()


def test_grazing_hits_do_not_fail_a_correct_camera(corpus):
    """The issue's material-preview case: at grazing incidence Mitsuba's ``si.p`` lies off the ray, and its
    reprojection exceeds the float32 bound (here 1.3e-3 px against 2.3e-4 for the pinhole), so a check of
    ``si.p`` failed correct cameras; the ray's own point ``o + t d`` is within the bound and the check passes."""
    path = str(corpus["graze"])
    cam = default_camera(path, "pinhole", None, None)
    sc = load_scene(path, cam, spp=1)
    centres, p_si, v = cast_pixel_centres(sc, cam)
    res = check_scene(sc, cam)
    err_si = np.linalg.norm(cam.project(p_si[v]) - centres[v], axis=1).max()
    assert err_si > res.bound and err_si > 1e-3, (err_si, res.row())
    assert res.ok and res.max < 0.5 * res.bound, res.row()


def test_far_scene_error_stays_within_the_float32_bound(corpus):
    """1e5 units from the origin float32 cannot give 1e-3 px to anyone: lincam's error stays under the bound it
    prints, the check says the tolerance is below it, and Mitsuba's own perspective sensor, checked the same
    way, is off by the same order (measured: lincam 6.6e-2 px, Mitsuba 4.1e-2, bound 0.43)."""
    path = corpus["far"]
    cam = default_camera(str(path), "pinhole", None, None)
    ours = check_scene(load_scene(str(path), cam, spp=1), cam)
    theirs = check_scene(mi.load_file(str(path)), cam)  # the scene's own perspective sensor, same camera
    assert np.linalg.norm(cam.centre[:3] / cam.centre[3]) > 0.9 * FAR
    assert ours.max <= ours.bound and ours.below_float32 and not ours.ok, ours.row()
    assert ours.max > 1e-3 and theirs.max > 1e-3  # neither is within 1e-3 px this far out
    assert ours.max < 4 * theirs.max, (ours.max, theirs.max)


@pytest.mark.slow
@pytest.mark.parametrize("far", [1e3, 1e4, 1e5])
def test_precision_far_from_the_origin(tmp_path, far):
    """The README's numbers: the `far` scene moved 1e3 / 1e4 / 1e5 units out, lincam's pinhole against Mitsuba's
    perspective on the same camera (printed with -s; measured 1.35e-3 / 7.4e-3 / 6.6e-2 px against
    6.5e-4 / 6.6e-3 / 4.1e-2): both grow with the distance, lincam's stays within its bound and within 4x."""
    path = write_far(tmp_path, far)
    cam = default_camera(str(path), "pinhole", None, None)
    ours = check_scene(load_scene(str(path), cam, spp=1), cam)
    theirs = check_scene(mi.load_file(str(path)), cam)
    print(f"far {far:g}: lincam {ours.max:.3g} px, Mitsuba perspective {theirs.max:.3g} px, bound {ours.bound:.3g}")
    assert ours.max <= ours.bound and ours.max < 4 * theirs.max, (ours.row(), theirs.max)
    assert 1e-7 * far < ours.max < 1e-5 * far  # grows with the distance (about 1.4e-6 x far at 11 px per unit)


# ------------------------------------------------------------------ renders
@pytest.mark.parametrize("scene, index", VIEWS, ids=[f"{s}-{i}" for s, i in VIEWS])
def test_every_kind_renders(corpus, scene, index):
    """Every kind through every sensor (the filmless one at 48 px wide): finite, lit, the film's channels."""
    path = str(corpus[scene])
    width = 48 if (scene, index) == BIG else None
    for kind in KINDS:
        cam = default_camera(path, kind, width, None, sensor_index=index)
        res = render(path, cam, spp=2, seed=1, sensor_index=index, progress=False)
        img = res.rgb
        assert img.shape[:2] == (cam.height, cam.width), kind
        assert np.all(np.isfinite(img)) and float(img.mean()) > 1e-3, (kind, float(img.mean()))
        assert res.settings["scene_sensor"]["type"] == SENSORS[scene][index]


def _matched_params():
    out = []
    for scene, i in VIEWS:
        kind = MATCHED_KIND.get(SENSORS[scene][i])
        if kind:
            out.append(pytest.param(scene, i, kind, marks=[pytest.mark.slow] if (scene, i) == BIG else [],
                                    id=f"{scene}-{i}-{kind}"))
    return out


@pytest.mark.parametrize("scene, index, kind", _matched_params())
def test_matched_camera_renders_mitsubas_own_image(corpus, scene, index, kind):
    """The camera matched to the sensor renders ``mi.render`` of the unmodified scene, same seed, with the
    scene's own integrator (the studio's path tracer with clips, the light tracer of ``envlit`` under its
    environment map), film (luminance, rgba with its alpha, xyz) and sampler: PSNR >= 60 dB, where two seeds
    of Mitsuba itself are below 60 dB (so the threshold tells them apart)."""
    path = corpus[scene]
    own = mitsuba_render(path, index, seed=7)
    other_seed = mitsuba_render(path, index, seed=8)
    cam = default_camera(str(path), kind, None, None, sensor_index=index)
    res = render(str(path), cam, seed=7, sensor_index=index, progress=False)
    ours = res.rgb if res.rgb.ndim == 3 else res.rgb[:, :, None]
    if "alpha" in res.channels:
        ours = np.concatenate([ours, res.channels["alpha"][:, :, None]], axis=2)
    assert ours.shape == own.shape
    assert psnr(own, other_seed) < 60
    assert psnr(own, ours) >= 60, psnr(own, ours)


def test_near_and_far_clips_cut_the_scene_for_every_kind(corpus):
    """The studio's sensor clips at depths 5.5 and 11 along its view. Every kind matched to it sees only points
    whose depth lies between the two planes (the ray's own points at its hits), and fewer of them than with
    the clips moved out of the way (``-D near=0.01 far=1e4``)."""
    path = str(corpus["studio"])
    sc0 = mi.load_file(path)
    T = np.array(sc0.sensors()[0].world_transform().matrix, dtype=np.float64).reshape(4, 4)
    eye, fwd = T[:3, 3], T[:3, 2] / np.linalg.norm(T[:3, 2])
    for kind in KINDS:
        cam = default_camera(path, kind, None, None)
        _, p, v = cast_pixel_centres(load_scene(path, cam, spp=1), cam, on_ray=True)
        _, _, v_open = cast_pixel_centres(load_scene(path, cam, spp=1, params={"near": 0.01, "far": 1e4}), cam)
        depth = (p[v] - eye) @ fwd
        assert v.sum() > 50 and v.sum() < v_open.sum() - 20, (kind, v.sum(), v_open.sum())
        assert depth.min() >= 5.5 - 1e-4 and depth.max() <= 11 + 1e-4, (kind, depth.min(), depth.max())


def test_film_channels_named_as_mitsuba(corpus, tmp_path):
    """Luminance, rgba and xyz films: the EXR lincam writes has the channel names of the EXR Mitsuba writes
    for the same film (Y; R, G, B, A; X, Y, Z)."""
    path = corpus["films"]
    sc = mi.load_file(str(path))
    for i, want in enumerate([("Y",), ("R", "G", "B", "A"), ("X", "Y", "Z")]):
        mi.render(sc, sensor=i, spp=1, integrator=mi.load_dict({"type": "path"}))
        ref = tmp_path / f"mi{i}.exr"
        sc.sensors()[i].film().bitmap().write(str(ref))
        out = tmp_path / f"ours{i}.exr"
        assert main(["render", str(path), "--camera", "pinhole", "--sensor-index", str(i), "--out", str(out),
                     "--quiet", "--spp", "1"]) == 0
        theirs, ours = list(read_exr(ref)[0]), list(read_exr(out)[0])
        assert tuple(theirs) == want and ours == theirs, (theirs, ours)


# ------------------------------------------------------------------ sensors
def test_lincams_own_sensors_match_their_kind(corpus, tmp_path, capsys):
    """The meter scene's `two_slit` and `linear_pinhole` sensors with `--camera KIND`: their own kind is their
    own camera (same map up to scale, same retina); the radiancemeter is refused with a kind, in one line naming
    it, and renders with a camera file (its <point>/<vector> properties read)."""
    path = corpus["meter"]
    sc = mi.load_file(str(path))
    for index, kind in ((1, "two-slit"), (2, "pinhole")):
        want = sc.sensors()[index].world_camera()
        cam = default_camera(str(path), kind, None, None, sensor_index=index)
        np.testing.assert_allclose(cam.retina_origin, want.retina_origin, atol=1e-12)
        np.testing.assert_allclose(cam.ex, want.ex, atol=1e-15)
        M, W = cam.map / np.abs(cam.map).max(), want.map / np.abs(want.map).max()
        np.testing.assert_allclose(M * np.sign(M.flat[np.abs(M).argmax()]), W * np.sign(W.flat[np.abs(W).argmax()]),
                                   atol=1e-12)
    out = tmp_path / "c.json"
    assert main(["camera", "two-slit", "--scene", str(path), "--sensor-index", "1", "--out", str(out)]) == 0
    assert "own two_slit sensor's camera" in json.loads(out.read_text())["comment"]
    msg = one_line_error(capsys, ["render", path, "--camera", "pinhole", "--out", tmp_path / "x.exr"])
    assert "'radiancemeter' sensor" in msg and not (tmp_path / "x.exr").exists()
    for index in (0, 1):  # the radiancemeter's and the two_slit's <point>/<vector> properties (were exit 70)
        exr = tmp_path / f"r{index}.exr"
        assert main(["render", str(path), "--camera", str(out), "--sensor-index", str(index), "--out", str(exr),
                     "--quiet"]) == 0
        st = json.loads(read_exr(exr)[1]["settings"])["scene_sensor"]
        assert st["type"] == SENSORS["meter"][index]
    assert st["slit1_point"] == [0.0, 0.0, -1.0] and st["slit2_dir"] == [1.0, 0.0, 0.0]


def test_camera_command_takes_params(corpus, tmp_path, capsys):
    """`lincam camera KIND --scene X.xml` takes `-D NAME=VALUE` as render and check do (the studio's film
    width is `$w`, 32 by default)."""
    out = tmp_path / "c.json"
    assert main(["camera", "pinhole", "--scene", str(corpus["studio"]), "-D", "w=20", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["width"] == 20
    capsys.readouterr()
    assert main(["camera", "pinhole", "--scene", str(corpus["studio"]), "--param", "w=24"]) == 0
    assert json.loads(capsys.readouterr().out)["width"] == 24
    msg = one_line_error(capsys, ["camera", "pinhole", "--scene", corpus["studio"], "-D", "w=abc"])
    assert "abc" in msg


def test_light_tracer_warns_for_cameras_it_is_biased_for(corpus, tmp_path, capsys):
    """`envlit` renders with ptracer: the pinhole (centred at its `to_world`) gets Mitsuba's image (tested
    above) and no warning; a non-central kind gets one warning line saying the environment map is biased."""
    path = str(corpus["envlit"])
    assert main(["render", path, "--camera", "pinhole", "--out", str(tmp_path / "p.exr"), "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err
    assert main(["render", path, "--camera", "two-slit", "--out", str(tmp_path / "t.exr"), "--quiet"]) == 0
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("lincam: warning:") and "ptracer" in err[0] and "biased" in err[0]
    assert "two-slit" in err[0]


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("case, edit, reason", [
    ("unknown plugin", ('<shape type="obj">', '<shape type="nosuchshape">'), "nosuchshape"),
    ("unused property", ('<shape type="obj">', '<shape type="obj"><float name="bogus" value="1"/>'), "bogus"),
    ("missing texture", ("textures/checker.png", "textures/gone.png"), "gone.png"),
    ("bad value", ('<float name="fov" value="42"/>', '<float name="fov" value="wide"/>'), "wide"),
    # the scene's sensor itself, which lincam's replaces: still Mitsuba's reason, with a camera file too
    ("sensor clips", ('<float name="far_clip" value="$far"/>', '<float name="far_clip" value="1"/>'), "near_clip"),
])
def test_a_scene_mitsuba_cannot_load_gets_mitsubas_reason(corpus, tmp_path, capsys, case, edit, reason):
    """Mitsuba refuses the scene; lincam says why in one line (exit 2), writes nothing, with a kind and with a
    camera file."""
    import shutil

    tag = case.replace(" ", "_")
    folder = corpus["studio"].parent.with_name(f"bad_{tag}")  # beside the studio: ../../common still resolves
    shutil.copytree(corpus["studio"].parent, folder)
    edited = [f for f in folder.rglob("*.xml") if edit[0] in f.read_text()]
    assert edited, edit  # the edit lands in the scene or in one of its includes
    for f in edited:
        f.write_text(f.read_text().replace(*edit))
    bad = folder / "scene.xml"
    with pytest.raises(RuntimeError):
        mi.load_file(str(bad))
    cam = tmp_path / "cam.json"
    cameras.save_camera(cameras.look_at("oblique", [1, 3, -7], [0, 0.5, 0], width=16, height=12), cam)
    for camera in ("pinhole", cam):
        out = tmp_path / "o.exr"
        msg = one_line_error(capsys, ["render", bad, "--camera", camera, "--out", out])
        assert reason in msg and "Mitsuba cannot" in msg, msg
        assert not out.exists() and not out.with_suffix(".png").exists()


def test_numbers_mitsuba_accepts_but_cannot_render(corpus, tmp_path, capsys):
    """Issue 21: a sampler with `sample_count` 0 (Mitsuba loads it) and a film 0 pixels wide are one line and
    exit 2 (were exit 70, and SIGFPE with --tile), nothing written; `--spp` overrides the 0."""
    src = corpus["studio"].read_text()
    zero = corpus["studio"].with_name("spp0.xml")
    zero.write_text(src.replace('<default name="spp" value="4"/>', '<default name="spp" value="0"/>'))
    assert mi.load_file(str(zero)).sensors()[0].sampler().sample_count() == 0
    out = tmp_path / "o.exr"
    for extra in ([], ["--tile", "8", "--sampler", "independent", "--filter", "box"]):
        msg = one_line_error(capsys, ["render", zero, "--camera", "pinhole", "--out", out, *extra])
        assert "`sample_count`: expected a positive integer, got 0" in msg and not out.exists()
    assert main(["render", str(zero), "--camera", "pinhole", "--out", str(out), "--quiet", "--spp", "1"]) == 0
    narrow = corpus["studio"].with_name("w0.xml")
    narrow.write_text(src.replace('<default name="w" value="32"/>', '<default name="w" value="0"/>'))
    for args in (["render", narrow, "--camera", "two-slit", "--out", tmp_path / "n.exr"],
                 ["check", narrow, "--camera", "pinhole"], ["camera", "pinhole", "--scene", narrow]):
        msg = one_line_error(capsys, args)
        assert "0x24" in msg and "at least 1 pixel" in msg
    assert not (tmp_path / "n.exr").exists()


# ------------------------------------------------------------------ spectral
@pytest.mark.slow
def test_spectral_variant_pinhole_equals_mitsuba(corpus):
    """In llvm_ad_spectral the matched pinhole renders Mitsuba's own image of the studio (textures, envmap,
    instances, clips), same seed."""
    try:
        renderer.set_variant("llvm_ad_spectral")
        path = corpus["studio"]
        own = mitsuba_render(path, 0, seed=3)
        cam = default_camera(str(path), "pinhole", None, None)
        ours = render(str(path), cam, seed=3, progress=False).rgb
        assert psnr(own, ours) >= 60, psnr(own, ours)
    finally:
        renderer.set_variant("llvm_ad_rgb")

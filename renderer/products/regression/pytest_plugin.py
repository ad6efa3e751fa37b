"""pytest plugin (entry point ``lincam``): the ``lincam_image_regression`` fixture, ``--lincam-update-refs`` and
``--lincam-report DIR``."""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np
import pytest

import cameras
import scenes
from cameras.atomic import write_text_atomic

from ...errors import ImageIOError, RendererError, UnknownSceneError, UnusableInputError
from ...pipeline.imageio import read_exr, write_exr, write_png
from ...pipeline.limits import SEED_MAX, check_int, check_render_size
from ...pipeline.render import default_camera
from ...pipeline.scene import resolve_scene
from ...plugins.variants import set_variant
from .compare import CRITERIA, Image, compare, comparison_picture, flip_arrays, load_image, settings_differences
from .report import write_report
from .stats import RGB_TO_XYZ
from .suite import DEFAULTS, Case, case_meta, render_case, update_reference

__all__ = ["pytest_addoption", "pytest_configure", "pytest_sessionfinish", "lincam_image_regression",
           "reference_path", "resolve_input", "check_settings", "obtained_path", "OBTAINED_TAG"]

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
#: Written into every obtained render (EXR attribute ``lincam:obtained``): only such a file is ever replaced or
#: removed by the fixture.
OBTAINED_TAG = "lincam_image_regression"
#: The largest reference file the fixture reads (bytes).
MAX_REFERENCE_BYTES = 1 << 30
_REPORT_KEY = pytest.StashKey[list]()


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("lincam")
    group.addoption("--lincam-update-refs", action="store_true", default=False,
                    help="write lincam image references (mean/variance EXR) instead of comparing with them; "
                         "each test that wrote one is reported as skipped")
    group.addoption("--lincam-report", metavar="DIR", default=None,
                    help="write one HTML page (DIR/index.html) of every lincam image comparison of the run")


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_REPORT_KEY] = []


def _fail(msg: str) -> None:
    pytest.fail(f"lincam_image_regression: {msg}", pytrace=False)


def reference_path(test_file: str | Path, test_name: str, reference: str | os.PathLike | None = None) -> Path:
    """Where a test's reference lives: next to the test file, as pytest-regressions' ``datadir``.

    Parameters
    ----------
    test_file : path
        The test module (``request.path``).
    test_name : str
        The test's name (``request.node.name``, parameter ids included); characters other than letters,
        digits, ``.``, ``_`` and ``-`` become ``_``.
    reference : path, optional
        ``None``: ``<test dir>/<module stem>/<test name>.exr``. A relative path is taken relative to the test
        file's folder and must stay inside it; an absolute path is used as it is.

    Raises
    ------
    ValueError
        A reference that is not a path, not an ``.exr`` file, or a relative path that leads outside the test
        file's folder (``..`` or links elsewhere, after resolving them).
    """
    base = Path(test_file).resolve().parent
    if reference is None:
        stem = _UNSAFE.sub("_", test_name).strip("_") or "reference"
        return base / Path(test_file).stem / f"{stem}.exr"
    if not isinstance(reference, str | os.PathLike) or not str(reference).strip():
        raise ValueError(f"`reference`: expected a path to an .exr file, got {reference!r}")
    ref = Path(reference)
    if ref.suffix.lower() != ".exr":
        raise ValueError(f"`reference`: expected an .exr file, got {str(reference)!r}")
    if ref.is_absolute():
        return ref
    p = base / ref
    rp = p.resolve()
    if rp != base and base not in rp.parents:
        raise ValueError(f"`reference` {str(reference)!r} lies outside the test's folder {str(base)!r} (it leads "
                         f"to {str(rp)!r}); use a path inside it, an absolute path, or none for "
                         f"{Path(test_file).stem}/<test name>.exr")
    return p


def obtained_path(reference: Path) -> Path:
    """``<name>.obtained.exr`` beside the reference ``<name>.exr``: the render a failed comparison obtained."""
    return reference.with_name(reference.stem + ".obtained.exr")


def resolve_input(value: Any, base: Path, what: str) -> Path:
    """A scene or camera file given to the fixture: a relative path is taken relative to ``base`` (the test
    file's folder), an absolute one as it is; it must be a regular file. Raises ValueError naming the path
    tried."""
    if not isinstance(value, str | os.PathLike) or not str(value).strip():
        raise ValueError(f"`{what}`: expected a path or name, got {value!r}")
    p = Path(value)
    p = p if p.is_absolute() else base / p
    if not p.exists():
        raise ValueError(f"`{what}`: no such file {str(p)!r} (relative paths are taken from the test file's folder "
                         f"{str(base)!r})")
    if not p.is_file():
        raise ValueError(f"`{what}`: {str(p)!r} is not a regular file")
    return p


def check_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """The fixture's settings over :data:`~renderer.products.regression.suite.DEFAULTS`, each checked
    (integers that are ints, not bools, floats or strings; the size and sample counts within Mitsuba's and the
    memory's limits, before anything is allocated). Raises ValueError naming the setting."""
    bad = set(settings) - set(DEFAULTS)
    if bad:
        raise ValueError(f"unknown setting(s) {sorted(bad)}; valid: {sorted(DEFAULTS)}")
    s = dict(DEFAULTS, **settings)
    try:
        for k in ("spp", "ref_spp", "width", "height"):
            check_int(s[k], f"`{k}`")
        for k in ("seed", "ref_seed"):
            check_int(s[k], f"`{k}`", 0, SEED_MAX)
        check_render_size(s["width"], s["height"], s["spp"], what="the test render")
        check_render_size(s["width"], s["height"], s["ref_spp"], what="the reference")
    except RendererError as e:
        raise ValueError(str(e)) from None
    a = s["alpha"]
    if isinstance(a, bool) or not isinstance(a, int | float) or not math.isfinite(a) or not 0 < a < 1:
        raise ValueError(f"`alpha`: expected a significance level in (0, 1), got {a!r}")
    if not isinstance(s["criterion"], str) or s["criterion"] not in CRITERIA:
        raise ValueError(f"`criterion`: expected one of {', '.join(map(repr, CRITERIA))}, got {s['criterion']!r}")
    return s


def _scene(scene: Any, base: Path) -> str:
    """A standard scene name as it is; anything else is a Mitsuba XML file relative to ``base``."""
    if isinstance(scene, str) and resolve_scene(scene).file is None:  # built in code: a standard scene
        return scene
    if not isinstance(scene, str | os.PathLike):
        raise ValueError(f"`scene`: expected a standard scene name ({', '.join(scenes.names())}) or a Mitsuba "
                         f"XML file, got {scene!r}")
    tried = Path(scene) if Path(scene).is_absolute() else base / Path(scene)
    if not tried.exists() and Path(scene).suffix.lower() != ".xml":
        raise ValueError(f"`scene`: {str(scene)!r} is neither a standard scene ({', '.join(scenes.names())}) nor a "
                         f"file (tried {str(tried)!r})")
    p = resolve_input(scene, base, "scene")
    if p.suffix.lower() != ".xml":
        raise ValueError(f"`scene`: {str(scene)!r} is neither a standard scene ({', '.join(scenes.names())}) nor "
                         f"a Mitsuba .xml file (tried {str(p)!r})")
    return str(p)


def _camera(camera: Any, scene: str, base: Path, w: int, h: int) -> cameras.LinearCamera:
    if isinstance(camera, cameras.LinearCamera):
        return camera if (camera.width, camera.height) == (w, h) else camera.with_size(w, h)
    if isinstance(camera, str) and camera in cameras.VIEW_KINDS and not (base / camera).exists():
        return default_camera(scene, camera, w, h)
    if not isinstance(camera, str | os.PathLike):
        raise ValueError(f"`camera`: expected a camera file, one of {', '.join(cameras.VIEW_KINDS)} or a "
                         f"cameras.LinearCamera, got {camera!r}")
    tried = Path(camera) if Path(camera).is_absolute() else base / Path(camera)
    if not tried.exists() and Path(camera).suffix.lower() != ".json":
        raise ValueError(f"`camera`: {str(camera)!r} is neither a kind ({', '.join(cameras.VIEW_KINDS)}) nor a "
                         f"camera file (tried {str(tried)!r})")
    p = resolve_input(camera, base, "camera")
    try:
        cam = cameras.load_camera(p)
    except (cameras.CameraError, OSError, ValueError) as e:
        raise ValueError(f"`camera` {str(p)!r}: {e}") from None
    return cam if (cam.width, cam.height) == (w, h) else cam.reframed(w, h)


def _load_reference(path: Path) -> Image:
    """The reference at ``path``: a regular file of bounded size holding a lincam mean/variance EXR."""
    if path.is_dir():
        raise ValueError(f"reference {path} is a folder, not an .exr file")
    if not path.is_file():
        raise ValueError(f"reference {path} is not a regular file")
    if path.stat().st_size > MAX_REFERENCE_BYTES:
        raise ValueError(f"reference {path} is {path.stat().st_size} bytes, more than {MAX_REFERENCE_BYTES}")
    try:
        ref = load_image(path)
    except ImageIOError as e:
        raise ValueError(f"reference {path}: {e}") from None
    if ref.var is None or ref.codes is not None:
        raise ValueError(f"reference {path} is not a lincam reference (no mean.R/G/B and var.R/G/B channels); "
                         f"recreate it with --lincam-update-refs")
    for what, a in (("mean", ref.rgb), ("variance", ref.var)):
        if not np.isfinite(a).all():
            raise ValueError(f"reference {path}: {int((~np.isfinite(a)).any(axis=-1).sum())} pixel(s) of its {what} "
                             f"are not finite (NaN or inf); recreate it with --lincam-update-refs")
    if (ref.var < 0).any():
        raise ValueError(f"reference {path}: negative variance; recreate it with --lincam-update-refs")
    return ref


def _is_ours(p: Path) -> bool:
    try:
        return read_exr(p)[1].get("obtained") == OBTAINED_TAG
    except (ImageIOError, OSError):
        return False


@pytest.fixture
def lincam_image_regression(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Callable:
    """Assert that a render matches its reference beyond Monte Carlo noise (the ``pooled`` z-test by default).

    Call it as ``lincam_image_regression(scene, camera, reference=None, spp=1024, ref_spp=16384, seed=7,
    width=40, height=30, alpha=0.01, criterion="pooled")``; ``scene`` is a standard scene name or a Mitsuba
    XML file; ``camera`` is a camera file, a kind name (the standard scene's default view, or matched to the XML
    scene's sensor) or a ``cameras.LinearCamera``. Relative paths (scene, camera file, reference) are taken
    relative to the test file's folder, whatever the working directory; absolute paths as they are. The
    reference is by default ``<test dir>/<module stem>/<test name>.exr`` (see :func:`reference_path`).

    Every argument is checked before anything renders or is read; a bad one, an unusable reference (not a
    lincam mean/variance EXR, non-finite, a folder, another size) or a missing one fails the test with one line.
    With ``--lincam-update-refs`` the reference is rendered (:func:`~renderer.products.regression.references.
    render_reference`: ``ref_spp`` samples, box filter, independent sampler, mean, variance and third moment) and
    written atomically, and the test is reported as skipped ("created/updated PATH"), never as passed; nothing
    else ever writes a reference. Otherwise the test renders at ``spp`` and compares: the headers first (camera,
    size, filter, variant, as ``lincam compare``), then the pixels. On failure the obtained render is kept beside
    the reference as ``<name>.obtained.exr`` (only a file the fixture wrote is ever replaced, and a passing test
    removes it) and the message names the report picture (``test | reference | |z|``, enlarged, colour bar with its
    scale) and the JSON result.
    """
    update = request.config.getoption("--lincam-update-refs")
    report_dir = tmp_path_factory.mktemp("lincam-report")
    base = Path(request.path).resolve().parent
    records = request.config.stash.get(_REPORT_KEY, None)

    def check(scene: Any, camera: Any, reference: str | os.PathLike | None = None, **settings: Any) -> Any:
        # every failure is raised outside the except clause: pytest would print the chained error too
        try:
            s = check_settings(settings)
            path = reference_path(request.path, request.node.name, reference)
            sc = _scene(scene, base)
            set_variant(None)
            cam = _camera(camera, sc, base, int(s["width"]), int(s["height"]))
            bad = None
        except (ValueError, UnknownSceneError, RendererError) as e:
            bad = str(e)
        if bad is not None:
            _fail(bad)
        case = Case(path.stem, sc, cam, path, s)
        if update:
            if path.exists() and not path.is_file():
                _fail(f"reference {path} exists and is not a regular file; not writing over it")
            existed = path.exists()
            path.parent.mkdir(parents=True, exist_ok=True)
            try:
                update_reference(case)
                bad = None
            except RendererError as e:
                bad = str(e)
            if bad is not None:
                _fail(bad)
            pytest.skip(f"lincam: {'updated' if existed else 'created'} {path}; rerun without --lincam-update-refs")
        if not path.exists():
            _fail(f"missing reference {path}; create it with `pytest --lincam-update-refs` (then rerun without it)")
        try:
            ref = _load_reference(path)
            bad = None
        except ValueError as e:
            bad = str(e)
        if bad is not None:
            _fail(bad)
        rh, rw = ref.rgb.shape[:2]
        if (rw, rh) != (cam.width, cam.height):
            _fail(f"{case.name}: size differs: test {cam.width}x{cam.height}, reference {rw}x{rh} ({path}); "
                  "recreate the reference with --lincam-update-refs")
        img = render_case(case)
        test = Image(img, meta=dict(case_meta(case, cam, mi.variant()), obtained=OBTAINED_TAG))
        diffs = settings_differences(test, ref)
        try:
            res, score = compare(test, ref, spp=int(s["spp"]), alpha=float(s["alpha"]), criterion=str(s["criterion"]))
            bad = None
        except ImageIOError as e:
            bad = f"{case.name}: {e}"
        if bad is not None:
            _fail(bad)
        ref_rgb = ref.rgb @ np.linalg.inv(RGB_TO_XYZ).T if ref.space == "xyz" else ref.rgb
        vmax = 2 * res.thresholds["z"]
        pic, k = comparison_picture(img, ref_rgb, score, vmax)
        png = report_dir / f"{case.name}.png"
        js = report_dir / f"{case.name}.json"
        write_png(png, pic, linear=False)
        legend = (f"|z| colour bar under the heat map: black 0, red {vmax / 3:.2f}, yellow {2 * vmax / 3:.2f}, "
                  f"white >= {vmax:.2f}; pixels enlarged {k}x")
        same = res.same and not diffs
        write_text_atomic(js, json.dumps({**json.loads(res.to_json()), "settings_differ": diffs,
                                          "reference": str(path), "legend": legend}, indent=2) + "\n")
        obtained = obtained_path(path)
        if records is not None:
            try:  # the report shows FLIP (HDR, the mean) when the flip-evaluator package is installed
                flip = float(flip_arrays(np.maximum(img, 0.0), np.maximum(ref_rgb, 0.0), "HDR")[1])
            except UnusableInputError:
                flip = None
            records.append({"test": request.node.nodeid, "same": same, "summary": res.summary(),
                            "settings_differ": diffs, "picture": str(png), "vmax": vmax, "reference": str(path),
                            "thresholds": res.thresholds, "flip": flip})
        if same:
            if obtained.is_file() and _is_ours(obtained):
                obtained.unlink()
            return res
        kept = ""
        if not obtained.exists() or (obtained.is_file() and _is_ours(obtained)):
            write_exr(obtained, {"rgb": img}, test.meta)
            kept = f"; obtained render kept as {obtained}"
        else:
            kept = f"; {obtained} exists and was not written by lincam: obtained render not kept"
        head = (f"the render's settings differ from the reference's: {'; '.join(diffs)} (recreate the reference "
                f"with --lincam-update-refs if that is intended); pixels: " if diffs else "")
        _fail(f"{case.name}: {head}{res.summary()}\nreport: {png} (test | reference | |z|; {legend}), {js} (the "
              f"comparison as JSON); reference {path}{kept}")

    return check


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """With ``--lincam-report DIR``: one HTML page of every image comparison of the run."""
    out = session.config.getoption("--lincam-report", None)
    records = session.config.stash.get(_REPORT_KEY, None)
    if not out or records is None:
        return
    write_report(Path(out), records)

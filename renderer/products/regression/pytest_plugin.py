"""pytest plugin (entry point ``lincam``): the ``lincam_image_regression`` fixture and ``--lincam-update-refs``."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cameras.atomic import write_text_atomic

from ...pipeline.imageio import write_png
from ...plugins.variants import set_variant
from .compare import Image, compare, load_image, side_by_side
from .stats import RGB_TO_XYZ
from .suite import DEFAULTS, Case, render_case, update_reference

__all__ = ["pytest_addoption", "lincam_image_regression", "reference_path"]

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("lincam")
    group.addoption("--lincam-update-refs", action="store_true", default=False,
                    help="write lincam image references (mean/variance EXR) instead of comparing with them; "
                         "each test that wrote one is reported as skipped")


def reference_path(test_file: str | Path, test_name: str, reference: str | Path | None = None) -> Path:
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
        file's folder; an absolute one must lie inside it.

    Raises
    ------
    ValueError
        A reference that is not an ``.exr`` file, or that leads outside the test file's folder (``..``,
        absolute paths or links elsewhere, after resolving them).
    """
    base = Path(test_file).resolve().parent
    if reference is None:
        stem = _UNSAFE.sub("_", test_name).strip("_") or "reference"
        return base / Path(test_file).stem / f"{stem}.exr"
    p = base / Path(reference)
    if p.suffix.lower() != ".exr":
        raise ValueError(f"lincam_image_regression: `reference`: expected an .exr file, got {str(reference)!r}")
    rp = p.resolve()
    if rp != base and base not in rp.parents:
        raise ValueError(f"lincam_image_regression: `reference` {str(reference)!r} lies outside the test's "
                                f"folder {str(base)!r}; keep references next to the test (a relative path, or "
                                f"none for {Path(test_file).stem}/<test name>.exr)")
    return p


@pytest.fixture
def lincam_image_regression(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Callable:
    """Assert that a render matches its reference beyond Monte Carlo noise (per-pixel z-test, Sidak).

    Call it as ``lincam_image_regression(scene, camera, reference=None, spp=1024, ref_spp=16384, seed=7,
    width=40, height=30, alpha=0.01, criterion="fwer")``; ``scene`` is a standard scene name or a Mitsuba XML
    file; ``camera`` is a camera file, a kind name (the standard scene's default view, or matched to the XML
    scene's sensor) or a ``cameras.LinearCamera``. The reference is found next to the test file (see
    :func:`reference_path`): by default ``<test dir>/<module stem>/<test name>.exr``.

    Without a reference the test fails saying how to create it. With ``--lincam-update-refs`` the
    reference is rendered (moment integrator, ``ref_spp``, box filter, independent sampler) and written
    atomically, and the test is reported as skipped ("created/updated PATH; rerun without
    --lincam-update-refs"), never as passed. On failure the message gives the verdict and the paths of the
    report picture (``test | reference | |z|``) and the JSON result.
    """
    update = request.config.getoption("--lincam-update-refs")
    report_dir = tmp_path_factory.mktemp("lincam-report")

    def check(scene: str, camera: Any, reference: str | Path | None = None, **settings: Any) -> Any:
        bad = set(settings) - set(DEFAULTS)
        if bad:
            raise TypeError(f"lincam_image_regression: unknown setting(s) {sorted(bad)}; valid: {sorted(DEFAULTS)}")
        try:
            path = reference_path(request.path, request.node.name, reference)
        except ValueError as e:
            pytest.fail(str(e), pytrace=False)
        set_variant(None)
        case = Case(path.stem, scene, camera, path, dict(DEFAULTS, **settings))
        if update:
            existed = path.exists()
            path.parent.mkdir(parents=True, exist_ok=True)
            update_reference(case)
            pytest.skip(f"lincam: {'updated' if existed else 'created'} {path}; rerun without --lincam-update-refs")
        if not path.exists():
            pytest.fail(f"lincam: missing reference {path}; create it with `pytest --lincam-update-refs` (then "
                        f"rerun without it)", pytrace=False)
        ref = load_image(path)
        img = render_case(case)
        res, score = compare(Image(img), ref, spp=int(case.settings["spp"]), alpha=float(case.settings["alpha"]),
                             criterion=str(case.settings["criterion"]))
        ref_rgb = ref.rgb @ np.linalg.inv(RGB_TO_XYZ).T if ref.space == "xyz" else ref.rgb
        vmax = 2 * res.thresholds["z"] if res.method == "z-test" else 1.0
        png = report_dir / f"{case.name}.png"
        js = report_dir / f"{case.name}.json"
        write_png(png, side_by_side(img, ref_rgb, score, vmax), linear=False)
        write_text_atomic(js, res.to_json() + "\n")
        if not res.same:
            pytest.fail(f"lincam: {case.name}: {res.summary()}\nreport: {png} (test | reference | |z|), {js} "
                        f"(the comparison as JSON); reference {path}", pytrace=False)
        return res

    return check

"""pytest plugin (entry point ``lincam``): the ``lincam_image_regression`` fixture and ``--lincam-update-refs``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

__all__ = ["pytest_addoption", "lincam_image_regression"]


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("lincam")
    group.addoption("--lincam-update-refs", action="store_true", default=False,
                    help="rewrite lincam image references (mean/variance EXR) instead of comparing with them")


@pytest.fixture
def lincam_image_regression(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Callable:
    """Assert that a render matches its reference beyond Monte Carlo noise (per-pixel z-test, Sidak).

    Call it as ``lincam_image_regression(scene, camera, reference, spp=1024, ref_spp=16384, seed=7,
    width=40, height=30, alpha=0.01, criterion="fwer")``; ``scene`` is a standard scene name or a Mitsuba XML
    file; ``camera`` is a camera file, a kind name (the standard scene's default view, or matched to the XML
    scene's sensor) or a ``cameras.LinearCamera``. With ``--lincam-update-refs`` the
    reference is re-rendered (moment integrator, ``ref_spp``) and written atomically instead. On failure
    the message gives the verdict and the path of a test | reference | difference picture.
    """
    update = request.config.getoption("--lincam-update-refs")
    report_dir = tmp_path_factory.mktemp("lincam-report")

    def check(scene: str, camera: Any, reference: str | Path, **settings: Any) -> Any:
        import numpy as np

        from .compare import Image, compare, load_image, side_by_side
        from .imageio import write_png
        from .regress import RGB_TO_XYZ
        from .suite import DEFAULTS, Case, render_case, update_reference
        from .variants import set_variant

        bad = set(settings) - set(DEFAULTS)
        if bad:
            raise TypeError(f"lincam_image_regression: unknown setting(s) {sorted(bad)}; valid: {sorted(DEFAULTS)}")
        set_variant(None)
        case = Case(Path(reference).stem, scene, camera, Path(reference), dict(DEFAULTS, **settings))
        if update:
            update_reference(case)
            return None
        if not case.reference.exists():
            pytest.fail(f"lincam: missing reference {case.reference}; create it with pytest --lincam-update-refs")
        ref = load_image(case.reference)
        img = render_case(case)
        res, score = compare(Image(img), ref, spp=int(case.settings["spp"]), alpha=float(case.settings["alpha"]),
                             criterion=str(case.settings["criterion"]))
        ref_rgb = ref.rgb @ np.linalg.inv(RGB_TO_XYZ).T if ref.space == "xyz" else ref.rgb
        vmax = 2 * res.thresholds["z"] if res.method == "z-test" else 1.0
        png = report_dir / f"{case.name}.png"
        write_png(png, side_by_side(img, ref_rgb, score, vmax), linear=False)
        from cameras.atomic import write_text_atomic

        write_text_atomic(report_dir / f"{case.name}.json", res.to_json() + "\n")
        if not res.same:
            pytest.fail(f"lincam: {case.name}: {res.summary()}\nreport: {png} (test | reference | |z|)")
        return res

    return check

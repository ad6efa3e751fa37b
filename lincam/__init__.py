"""lincam: a multiperspective renderer for linear cameras — the one public namespace.

``import lincam`` gives the stated public API: what :data:`__all__` lists stays importable from here across
releases, wherever its code lives (``tests/test_public_api.py`` keeps the list). The modules behind it
(:mod:`cameras`, :mod:`renderer`, :mod:`scenes`) are the implementation: their paths may move.
``python -m lincam`` is the ``lincam`` command (:func:`lincam.command.main`: a Ctrl-C while the renderer
imports is one line and exit 130).

Imports: :mod:`cameras`, :mod:`renderer`, :mod:`scenes`, lazily — the geometry names load NumPy only;
the first rendering name (or :func:`set_variant`) loads Mitsuba and registers lincam's plugins.

Examples
--------
>>> import lincam
>>> cam = lincam.look_at("two-slit", [0, 0, 0], [0, 0, 1], fov=40, width=64, height=48)
>>> cam.kind
'two-slit'
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> the module that defines it (imported on first use).
_EXPORTS: dict[str, str] = {
    # geometry (pure NumPy)
    **dict.fromkeys([
        "LinearCamera", "CAMERA_TYPES", "VIEW_KINDS", "classify", "classify_nd", "Classification",
        "pinhole", "orthographic", "two_slit", "pushbroom", "pencil", "oblique", "from_lines", "from_map",
        "from_glc", "from_perspective", "look_at", "look_at_retina", "load_camera", "save_camera",
        "camera_from_dict", "direct_projection", "inverse_projection", "lift", "fundamental_matrix",
        "essential_matrix", "estimate_relative_pose", "relative_pose", "RelativePose", "RelativePoseEstimate",
        "EstimationFailure", "ransac", "LinearCongruence", "glc_congruence", "CameraError", "CameraFileError",
        "NotAdmissibleError", "IllConditionedWarning",
    ], "cameras"),
    **dict.fromkeys(["stereo_compatible", "rectify", "stereo_partner", "StereoCompatibility", "RectifiedPair"],
                    "cameras.epipolar"),
    # rendering (Mitsuba)
    **dict.fromkeys(["set_variant", "choose_variant", "DEFAULT_VARIANT", "sensor_dict", "set_camera",
                     "RendererError", "UnknownSceneError", "UnknownVariantError", "LLVMUnavailableError",
                     "ImageIOError"], "renderer"),
    **dict.fromkeys(["render", "RenderResult", "RenderSettings", "save_result", "load_scene", "default_camera"],
                    "renderer.pipeline.render"),
    **dict.fromkeys(["resolve_scene", "SceneSource", "DictScene"], "renderer.pipeline.scene"),
    **dict.fromkeys(["check_scene", "CheckResult"], "renderer.pipeline.check"),
    **dict.fromkeys(["read_exr", "write_exr", "write_png"], "renderer.pipeline.imageio"),
    # products
    **dict.fromkeys(["StereoDataset", "generate_stereo"], "renderer.products.stereo"),
    **dict.fromkeys(["STATUS", "NO_HIT", "OUTSIDE", "OCCLUDED", "VISIBLE"], "renderer.products.stereo.truth"),
    **dict.fromkeys(["compare", "compare_files", "CompareResult", "load_image"],
                    "renderer.products.regression.compare"),
    **dict.fromkeys(["render_panorama", "PanoramaSpec"], "renderer.products.multiperspective.panorama"),
    # scenes and the command line
    "scene_names": "scenes",
    "main": "lincam.command",
}
#: Public names whose definition has another name in its module.
_RENAMED = {"generate_stereo": "generate", "scene_names": "names"}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'lincam' has no attribute {name!r}")
    # a renderer module imports the renderer package first, which registers lincam's plugins
    value = getattr(importlib.import_module(module), _RENAMED.get(name, name))
    globals()[name] = value  # cache: the next lookup is an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # what type checkers and IDEs see (the same names, imported eagerly)
    from cameras import *  # noqa: F403
    from cameras.epipolar import RectifiedPair, StereoCompatibility, rectify, stereo_compatible, stereo_partner  # noqa: F401
    from lincam.command import main  # noqa: F401
    from renderer import *  # noqa: F403
    from renderer.pipeline.check import CheckResult, check_scene  # noqa: F401
    from renderer.pipeline.imageio import read_exr, write_exr, write_png  # noqa: F401
    from renderer.pipeline.render import (  # noqa: F401
        RenderResult,
        RenderSettings,
        default_camera,
        load_scene,
        render,
        save_result,
    )
    from renderer.pipeline.scene import DictScene, SceneSource, resolve_scene  # noqa: F401
    from renderer.products.multiperspective.panorama import PanoramaSpec, render_panorama  # noqa: F401
    from renderer.products.regression.compare import CompareResult, compare, compare_files, load_image  # noqa: F401
    from renderer.products.stereo import StereoDataset  # noqa: F401
    from renderer.products.stereo import generate as generate_stereo  # noqa: F401
    from renderer.products.stereo.truth import NO_HIT, OCCLUDED, OUTSIDE, STATUS, VISIBLE  # noqa: F401
    from scenes import names as scene_names  # noqa: F401

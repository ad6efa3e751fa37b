"""lincam's renderer: Mitsuba 3 sensor plugins for linear cameras, the render pipeline, products and the CLI.

Four layers, each importing only the ones below it (and :mod:`cameras`, :mod:`scenes`)::

    renderer.cli        the ``lincam`` command, one module per command group
    renderer.products   stereo datasets, multiperspective pictures, regression testing, batches
    renderer.pipeline   one render: scenes and XML, render, film and image I/O, check, tiles, executor
    renderer.plugins    what Mitsuba instantiates: sensors, samplers, integrators; variant activation

with :mod:`renderer.errors` under all of them. Importing :mod:`renderer` registers the sensor plugins
(``linear``, ``two_slit``, ``pushbroom``, ``pencil``, ``oblique``, ``linear_pinhole``, ``linear_orthographic``,
``glc_mosaic``, ``ods``), the ``lincam_pixel`` sampler and, in AD variants, the ``direct_camera_ad`` integrator,
for the active Mitsuba variant and for every variant set later. Use :func:`renderer.set_variant` to pick one
with the libLLVM check. The module paths before the four layers (``renderer.stereo``, ``renderer.compare``,
...) still import, with a ``DeprecationWarning`` naming the new path (:mod:`renderer._moved`); the names that do
not move are :mod:`lincam`'s.
"""

from . import _moved
from .errors import ImageIOError, LLVMUnavailableError, RendererError, UnknownSceneError, UnknownVariantError
from .plugins import PLUGINS, register, sensor_dict, set_camera
from .plugins.variants import DEFAULT_VARIANT, choose_variant, set_variant

_moved.install()  # old module paths (renderer.stereo, renderer.compare, ...) forwarded with a DeprecationWarning

__all__ = [
    "DEFAULT_VARIANT", "ImageIOError", "LLVMUnavailableError", "PLUGINS", "RendererError", "UnknownSceneError",
    "UnknownVariantError", "choose_variant", "register", "sensor_dict", "set_camera", "set_variant",
]

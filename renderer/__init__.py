"""lincam's renderer: Mitsuba 3 sensor plugins for linear cameras, rendering, checks, image I/O, CLI.

Importing it registers the sensor plugins (``linear``, ``two_slit``, ``pushbroom``, ``pencil``,
``oblique``, ``linear_pinhole``, ``linear_orthographic``, ``glc_mosaic``, ``ods``) and, in AD variants, the
``direct_camera_ad`` integrator, for the active Mitsuba variant and for every variant set later. Use
:func:`renderer.set_variant` to pick one with the libLLVM check.
"""

from .errors import ImageIOError, LLVMUnavailableError, RendererError, UnknownSceneError, UnknownVariantError
from .sensors import PLUGINS, register, sensor_dict
from .variants import DEFAULT_VARIANT, choose_variant, set_variant

__all__ = [
    "DEFAULT_VARIANT", "ImageIOError", "LLVMUnavailableError", "PLUGINS", "RendererError", "UnknownSceneError",
    "UnknownVariantError", "choose_variant", "register", "sensor_dict", "set_variant",
]

"""lincam's sampler plugins: ``lincam_pixel`` (seeded per global pixel, for tiled renders).

Imports: :mod:`renderer.plugins.base` only.
"""

from .pixel import PixelSampler

__all__ = ["PixelSampler"]

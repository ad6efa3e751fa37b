"""lincam's integrator plugins: ``direct_camera_ad`` (gradients that follow the camera rays, AD variants only).

Imports: Mitsuba's own Python integrators only.
"""

from .camera_ad import INTEGRATOR_NAME

__all__ = ["INTEGRATOR_NAME"]

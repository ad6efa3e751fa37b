"""Exception types raised by the geometry core."""

from __future__ import annotations

__all__ = ["CameraError", "NotAdmissibleError", "CameraFileError"]


class CameraError(ValueError):
    """A camera, line or map given by the user is invalid; the message names the argument."""


class NotAdmissibleError(CameraError):
    """A 4x4 (or (d+1)x(d+1)) matrix is not an admissible map: it induces no camera."""


class CameraFileError(CameraError):
    """A camera file (JSON/TOML/dict) is malformed or inconsistent."""

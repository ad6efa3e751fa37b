"""Exception types raised by the geometry core."""

from __future__ import annotations

__all__ = ["CameraError", "NotAdmissibleError", "CameraFileError", "IllConditionedWarning"]


class CameraError(ValueError):
    """A camera, line or map given by the user is invalid; the message names the argument."""


class NotAdmissibleError(CameraError):
    """A 4x4 (or (d+1)x(d+1)) matrix is not an admissible map: it induces no camera."""


class CameraFileError(CameraError):
    """A camera file (JSON/TOML/dict) is malformed or inconsistent."""


class IllConditionedWarning(UserWarning):
    """A map or camera is close to a degenerate one: its kind is decided, but a small change could alter it."""

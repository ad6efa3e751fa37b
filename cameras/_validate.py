"""Argument checking shared by the geometry modules (messages name the argument)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import CameraError

__all__ = ["as_float_array", "as_vector", "as_positive_int", "describe", "is_number"]


def is_number(value: Any) -> bool:
    """Whether ``value`` is one real scalar (Python or NumPy int or float; ``bool`` and strings are not)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def describe(value: Any) -> str:
    """A short description of what was received, for error messages."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return f"{type(value).__name__} {value!r}"[:120]
    if arr.ndim == 0:
        return f"{arr.item()!r}"
    if arr.size <= 16:
        return f"shape {arr.shape} {np.array2string(arr, precision=4, separator=', ')}"
    return f"shape {arr.shape}"


def as_float_array(name: str, value: Any, shape: tuple | None = None, *, last: int | None = None,
                   error: type[Exception] = CameraError) -> np.ndarray:
    """Convert to a finite float64 array, checking the full shape or the last axis length."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise error(f"`{name}`: expected an array of numbers, got {describe(value)}") from None
    if shape is not None and arr.shape != tuple(shape):
        want = "x".join(str(s) for s in shape) if len(shape) > 1 else f"{shape[0]} numbers"
        raise error(f"`{name}`: expected {want}, got {describe(value)}")
    if last is not None and (arr.ndim == 0 or arr.shape[-1] != last):
        raise error(f"`{name}`: expected an array of shape (..., {last}), got {describe(value)}")
    if not np.all(np.isfinite(arr)):
        raise error(f"`{name}`: expected finite numbers, got NaN or infinite values in {describe(value)}")
    return arr


def as_vector(name: str, value: Any, n: int = 3, *, nonzero: bool = False,
              error: type[Exception] = CameraError) -> np.ndarray:
    """A finite vector of length ``n`` (optionally non-zero)."""
    arr = as_float_array(name, value, (n,), error=error)
    if nonzero and not np.any(arr):
        raise error(f"`{name}`: expected a non-zero vector, got {describe(value)}")
    return arr


def as_positive_int(name: str, value: Any, error: type[Exception] = CameraError) -> int:
    """A strictly positive integer (image sizes)."""
    if not is_number(value):
        raise error(f"`{name}`: expected a positive integer, got {describe(value)}")
    if not np.isfinite(value) or value != int(value) or int(value) <= 0:
        raise error(f"`{name}`: expected a positive integer, got {value!r}")
    return int(value)

"""Choosing and activating a Mitsuba variant: CUDA when a GPU is present, else LLVM (checked first)."""

from __future__ import annotations

import os
import shutil

import mitsuba as mi

from ..errors import RendererError, UnknownVariantError
from .llvm import check_llvm

__all__ = ["DEFAULT_VARIANT", "KNOWN_VARIANTS", "choose_variant", "set_variant", "gpu_present"]

DEFAULT_VARIANT = "llvm_ad_rgb"
#: The variants lincam documents and tests (any other installed variant is accepted too).
KNOWN_VARIANTS = ("llvm_ad_rgb", "cuda_ad_rgb", "scalar_rgb", "llvm_rgb", "cuda_rgb", "scalar_spectral",
                  "llvm_ad_spectral", "cuda_ad_spectral")


def gpu_present() -> bool:
    """True when an NVIDIA driver is visible (device node or nvidia-smi)."""
    return os.path.exists("/dev/nvidiactl") or shutil.which("nvidia-smi") is not None


def _installed() -> list[str]:
    return list(mi.variants())


def choose_variant(requested: str | None = None) -> str:
    """Validate ``requested`` (or pick: ``cuda_ad_rgb`` with a GPU, else ``llvm_ad_rgb``).

    Raises
    ------
    UnknownVariantError
        The name is not an installed Mitsuba variant (the message lists them).
    LLVMUnavailableError
        An LLVM variant was asked for (or picked) and no usable libLLVM is installed.
    """
    installed = _installed()
    if requested is None:
        if gpu_present() and "cuda_ad_rgb" in installed:
            try:
                _activate("cuda_ad_rgb")
                return "cuda_ad_rgb"
            except RendererError:
                pass
        requested = DEFAULT_VARIANT
    if requested not in installed:
        raise UnknownVariantError(f"`variant`: expected one of {', '.join(installed)}, got {requested!r}")
    if requested.startswith("llvm"):
        check_llvm()
    return requested


def _activate(name: str) -> None:
    try:
        mi.set_variant(name)
    except (ImportError, RuntimeError) as e:
        raise RendererError(f"`variant`: Mitsuba could not load {name!r}: {e}") from None


def set_variant(requested: str | None = None) -> str:
    """Choose (see :func:`choose_variant`), activate and register lincam's plugins; returns the name."""
    name = choose_variant(requested)
    _activate(name)  # the variant callback of renderer.plugins registers lincam's plugins in it
    return name

"""Exception types of the renderer (all carry a message meant for the user)."""

from __future__ import annotations

__all__ = ["RendererError", "LLVMUnavailableError", "UnknownSceneError", "UnknownVariantError", "ImageIOError",
           "WriteError", "UnusableInputError", "DatasetBusyError"]


class RendererError(RuntimeError):
    """Rendering failed for a reason the user can act on."""


class LLVMUnavailableError(RendererError):
    """No usable system libLLVM (>= 16) for Mitsuba's LLVM variants; the message says how to fix it."""


class UnknownSceneError(ValueError):
    """A scene name that is not a standard scene and not a readable file."""


class UnknownVariantError(ValueError):
    """A Mitsuba variant name that is not installed or not known."""


class ImageIOError(RendererError):
    """An image could not be read or written, or lacks the expected channels."""


class WriteError(ImageIOError):
    """An output file could not be written (full disk, read-only folder, ...); the previous file is intact."""


class UnusableInputError(ImageIOError):
    """An input that cannot be judged (non-finite pixels, unreadable or mismatched images, invalid options)."""


class DatasetBusyError(RendererError):
    """A dataset folder is being written by another live process."""

"""Synthetic stereo datasets of linear cameras with exact ground truth (``lincam stereo``) and their loader.

Three modules: :mod:`~renderer.products.stereo.truth` (dense ground truth and calibrations of one pair) and
:mod:`~renderer.products.stereo.rectified` (rectified pairs of every planes family: cameras, disparities, masks,
calib.txt, the per-row model) below :mod:`~renderer.products.stereo.dataset` (pairs, the dataset format,
generation, resuming, locking, loading).
Imports: :mod:`renderer.pipeline`, :mod:`renderer.plugins`, :mod:`cameras`, :mod:`scenes`.
"""

from .dataset import Dataset, DatasetLock, Pair, StereoDataset, generate, generate_pair, load

__all__ = ["Dataset", "DatasetLock", "Pair", "StereoDataset", "generate", "generate_pair", "load"]

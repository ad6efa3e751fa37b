"""Synthetic stereo datasets of linear cameras with exact ground truth (``lincam stereo``) and their loader.

Modules, bottom up: :mod:`~renderer.products.stereo.truth` (dense ground truth and calibrations of one pair),
:mod:`~renderer.products.stereo.rectified` (rectified pairs of every planes family: cameras, disparities, masks,
calib.txt, the per-row model), :mod:`~renderer.products.stereo.plan` (the typed settings, kinds, viewpoints,
baselines, splits, a pair's cameras), :mod:`~renderer.products.stereo.transaction` (temporary folder,
complete-marker, lock, resume), :mod:`~renderer.products.stereo.reading` (:class:`StereoDataset`, ``load``),
:mod:`~renderer.products.stereo.pictures` (``epipolar.png``), and on top
:mod:`~renderer.products.stereo.dataset` (generation; it re-exports the public names of the others).
Imports: :mod:`renderer.pipeline`, :mod:`renderer.plugins`, :mod:`cameras`, :mod:`scenes`.
"""

from .dataset import Dataset, DatasetLock, Pair, StereoDataset, StereoSettings, generate, generate_pair, load

__all__ = ["Dataset", "DatasetLock", "Pair", "StereoDataset", "StereoSettings", "generate", "generate_pair", "load"]

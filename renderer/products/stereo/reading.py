"""Reading a stereo dataset back: :func:`load` (the manifest, checked), :class:`Dataset` and :class:`Pair`
(lazily read files), :class:`StereoDataset` (map-style items of arrays for training).

Every file is read bounded and never through a symbolic link (:mod:`cameras.safeio`): a dataset from someone
else is safe to open.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

import cameras
from cameras import LinearCamera
from cameras.camfile import read_data_file
from cameras.epipolar import QuadricRectification
from cameras.safeio import MAX_IMAGE_FILE, check_input, load_npz

from ...errors import RendererError
from ...pipeline.imageio import read_exr, read_pfm
from .plan import SPLITS
from .transaction import FORMAT, FORMAT_VERSION, PAIR_ID, pair_state

__all__ = ["Pair", "Dataset", "StereoDataset", "load"]


def _pair_camera(folder: Path, v: int) -> LinearCamera:
    p = folder / f"cam{v}.json"
    d = read_data_file(p, "camera file", RendererError, follow_symlinks=False)
    try:
        return cameras.camera_from_dict(d)
    except cameras.CameraFileError as e:
        raise RendererError(f"{p}: {e}") from None


def _read_pair_exr(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """An EXR of a pair: a regular file inside the pair folder (no link), of a bounded size."""
    check_input(path, "pair image", MAX_IMAGE_FILE, RendererError, follow_symlinks=False)
    return read_exr(path)


def _read_pair_pfm(path: Path) -> np.ndarray:
    """A PFM of a pair (``disp{v}.pfm``): a regular file inside the pair folder (no link), of a bounded size."""
    check_input(path, "pair disparity", MAX_IMAGE_FILE, RendererError, follow_symlinks=False)
    return read_pfm(path)


def _is_pair_folder(f: Path) -> bool:
    """A real folder (not a link to one) whose name is a pair id."""
    try:
        return PAIR_ID.fullmatch(f.name) is not None and stat.S_ISDIR(os.lstat(f).st_mode)
    except OSError:
        return False


_EPIPOLAR_MATRICES = ("F", "E", "K0", "K1", "M0", "M1", "camera0_from_world", "relative_pose")


@dataclass
class Pair:
    """One stereo pair of a dataset (files loaded lazily)."""

    path: Path
    info: dict[str, Any]

    @cached_property
    def cameras(self) -> tuple[LinearCamera, LinearCamera]:
        return _pair_camera(self.path, 0), _pair_camera(self.path, 1)

    @cached_property
    def matches(self) -> dict[str, np.ndarray]:
        W, H = self.cameras[0].width, self.cameras[0].height
        # each array holds at most one row of <= 3 float64 per pixel of a view
        return load_npz(self.path / "matches.npz", "matches file", 24 * W * H, RendererError,
                        max_file_bytes=8 * (24 * W * H + 4096) + 2**16, follow_symlinks=False)

    @cached_property
    def quadric_rectification(self) -> QuadricRectification | None:
        """The :class:`~cameras.epipolar.QuadricRectification` of a pair rectified by resampling (oblique pairs
        of ``--rectified``: ``rectification.json`` says ``resampled: true``), None for any other pair. With it,
        ``depth_from_disparity(pixels, disp0)`` turns view 0's disparities into distances along its rays,
        ``rays(v, pixels)`` gives the rays of rectified pixels and ``rectified_coordinates(v, X)`` projects."""
        p = self.path / "rectification.json"
        if not p.exists():
            return None
        d = read_data_file(p, "rectification file", RendererError, follow_symlinks=False)
        if not isinstance(d, dict) or not d.get("resampled"):
            return None
        try:
            return QuadricRectification.from_dict(d.get("quadrics", {}), *self.cameras)
        except cameras.CameraError as e:
            raise RendererError(f"{p}: {e}") from None

    @cached_property
    def epipolar(self) -> dict[str, Any]:
        """``epipolar.json`` with its matrices (``F``, ``E``, ``K0``, ``K1``, ``M0``, ``M1``,
        ``camera0_from_world``, ``relative_pose``) as float64 arrays; the other fields as written."""
        d = read_data_file(self.path / "epipolar.json", "epipolar file", RendererError, follow_symlinks=False)
        if isinstance(d, dict):
            for k in _EPIPOLAR_MATRICES:
                if isinstance(d.get(k), list):
                    try:
                        d[k] = np.asarray(d[k], dtype=np.float64)
                    except (TypeError, ValueError):
                        pass  # not numbers: left as written
        return d

    def view(self, i: int) -> dict[str, np.ndarray]:
        """View ``i``: ``rgb`` (H, W, 3), ``depth`` (H, W), ``position`` (H, W, 3: world hit points).

        Format 2 reads the exact pixel-centre ground truth of ``gt{i}.exr``; format 1 the filtered AOVs that
        ``im{i}.exr`` held then.
        """
        ch, _ = _read_pair_exr(self.path / f"im{i}.exr")
        rgb = np.stack([ch[c] for c in "RGB"], axis=2)
        if (self.path / f"gt{i}.exr").exists():
            gt = self.truth(i)
            return {"rgb": rgb, "depth": gt["depth"], "position": gt["points"]}
        return {"rgb": rgb, "depth": ch["depth.Z"], "position": np.stack([ch[f"position.{c}"] for c in "XYZ"], axis=2)}

    def truth(self, i: int) -> dict[str, np.ndarray]:
        """Dense ground truth of view ``i`` (``gt{i}.exr``, format 2): ``depth``, ``points``, ``corr``,
        ``status`` and, for pinholes, ``zdepth`` (see :func:`renderer.products.stereo.truth.dense_ground_truth`)."""
        ch, _ = _read_pair_exr(self.path / f"gt{i}.exr")
        out = {"depth": ch["depth.Z"], "points": np.stack([ch[f"points.{c}"] for c in "XYZ"], axis=2),
               "corr": np.stack([ch["corr.X"], ch["corr.Y"]], axis=2), "status": ch["status"].astype(np.uint8)}
        if "zdepth" in ch:
            out["zdepth"] = ch["zdepth"]
        return out


@dataclass
class Dataset:
    """A loaded dataset: its manifest and pairs."""

    path: Path
    manifest: dict[str, Any]

    @property
    def pairs(self) -> list[Pair]:
        return [Pair(self.path / p["id"], p) for p in self.manifest["pairs"]
                if pair_state(self.path / p["id"])[0] in ("complete", "legacy")]  # ids checked by load()

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, i: int) -> Pair:
        return self.pairs[i]


class StereoDataset:
    """A map-style dataset of a lincam stereo folder, for training: ``len(ds)``, ``ds[i]`` (a dict of arrays).

    PyTorch's ``DataLoader`` accepts it as it is (lincam does not import torch): every item holds NumPy
    arrays of fixed shapes, so the default collate stacks them. Files are read when an item is asked for.

    ``ds[i]`` has ``image0``, ``image1`` (H, W, 3 float32 linear RGB), ``depth0``, ``depth1`` (H, W; distance
    along the ray from the retina, ``inf`` where no hit), ``points0``, ``points1`` (H, W, 3 world hit
    points, ``nan`` where none), ``corr0``, ``corr1`` (H, W, 2: continuous pixel coordinates (x, y) of the
    pixel's point in the other view, pixel (i, j) centred at (i + 0.5, j + 0.5); ``nan`` unless visible in
    both), ``status0``, ``status1`` (H, W uint8, codes :data:`renderer.products.stereo.truth.STATUS`), ``map0``,
    ``map1`` (4, 4 admissible maps) and ``retina0``, ``retina1`` (3, 3: rows origin, ex, ey), all in world
    coordinates of the pair; ``flow0``, ``flow1`` (H, W, 2 float32): ``corr - pixel centre``, the optical flow
    into the other view (``nan`` where ``corr`` is); ``disp0``, ``disp1`` (H, W float32) where the pair is
    rectified (``disp{v}.pfm``: view 0's ``x0 - x1``, MiddEval3's convention for both views, ``inf`` where no
    hit); and the strings ``kind0``, ``kind1`` (camera types), ``scene`` and ``split`` (``""`` without
    splits), which PyTorch's default collate gathers into lists.

    Parameters
    ----------
    path : str or path-like
        A dataset folder written by ``lincam stereo`` (format version 2 or 3).
    split : {"train", "val", "test"}, optional
        Only the pairs of that split (the dataset must have been made with ``--split``).
    transform : callable, optional
        Applied to every item (the dict above) before it is returned, e.g. cropping or conversion to tensors.

    Examples
    --------
    >>> ds = StereoDataset("stereo_out")            # doctest: +SKIP
    >>> item = ds[0]; item["corr0"].shape           # doctest: +SKIP
    (240, 320, 2)
    """

    def __init__(self, path: str | os.PathLike, split: str | None = None,
                 transform: Callable[[dict[str, Any]], Any] | None = None) -> None:
        if transform is not None and not callable(transform):
            raise TypeError(f"`transform`: expected a callable taking an item dict, got {type(transform).__name__}")
        self.transform = transform
        self._ds = load(path)
        version = int(self._ds.manifest.get("version", 0))
        if version < 2:
            raise RendererError(f"{path}: a dataset of format version {version} has no dense ground truth (format 2); "
                                f"regenerate it with this lincam (`lincam stereo --out NEW ...`)")
        pairs = self._ds.pairs
        if split is not None:
            if split not in SPLITS:
                raise RendererError(f"`split`: expected one of {', '.join(SPLITS)}, got {split!r}")
            if not self._ds.manifest["settings"].get("split"):
                raise RendererError(f"{path}: the dataset has no splits (made without --split)")
            pairs = [p for p in pairs if p.info.get("split") == split]
        self._pairs = pairs
        self.path = Path(path)
        self.split = split

    def __len__(self) -> int:
        return len(self._pairs)

    def pair(self, i: int) -> Pair:
        """The :class:`Pair` of item ``i`` (its folder, manifest entry and lazily read files)."""
        if not -len(self) <= i < len(self):
            raise IndexError(f"item {i} of a dataset of {len(self)} pairs")
        return self._pairs[i]

    def camera(self, i: int, v: int) -> LinearCamera:
        """The :class:`cameras.LinearCamera` of view ``v`` (0 or 1) of item ``i``."""
        if v not in (0, 1):
            raise ValueError(f"`v`: expected view 0 or 1, got {v!r}")
        return self.pair(i).cameras[v]

    def local_pair(self, i: int) -> tuple[LinearCamera, LinearCamera, np.ndarray, np.ndarray]:
        """The cameras of item ``i`` in their own rigid frames (:meth:`cameras.LinearCamera.local`) and the true
        relative pose between those frames: ``(cam0_local, cam1_local, R, t)`` with ``X1 = R @ X0 + t`` for a
        point ``X0`` of camera 0's frame, ``[[R, t], [0, 1]] = inv(F1) @ F0`` — what
        :func:`cameras.epipolar.estimate_relative_pose` takes and estimates (``t`` in scene units: metric for
        non-central cameras, but for a rectified pair, whose rays all meet one line: ``t`` along it is not seen,
        and the estimate says so in its ``gauge``)."""
        cam0, cam1 = self.pair(i).cameras
        (local0, F0), (local1, F1) = cam0.local(), cam1.local()
        T = np.linalg.solve(F1, F0)
        return local0, local1, T[:3, :3], T[:3, 3]

    def __getitem__(self, i: int) -> dict[str, np.ndarray]:
        p = self.pair(i)
        out: dict[str, np.ndarray] = {}
        for v in (0, 1):
            ch, _ = _read_pair_exr(p.path / f"im{v}.exr")
            out[f"image{v}"] = np.stack([ch[c] for c in "RGB"], axis=2).astype(np.float32)
            gt = p.truth(v)
            out[f"depth{v}"] = gt["depth"].astype(np.float32)
            out[f"points{v}"] = gt["points"].astype(np.float32)
            out[f"corr{v}"] = gt["corr"].astype(np.float32)
            out[f"status{v}"] = gt["status"]
            cam = p.cameras[v]
            out[f"map{v}"] = cam.map.astype(np.float64)
            out[f"retina{v}"] = np.stack([cam.retina_origin, cam.ex, cam.ey]).astype(np.float64)
            h, w = gt["corr"].shape[:2]
            centres = np.stack(np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5), axis=2)
            out[f"flow{v}"] = (gt["corr"] - centres).astype(np.float32)
            if (p.path / f"disp{v}.pfm").exists():
                out[f"disp{v}"] = _read_pair_pfm(p.path / f"disp{v}.pfm").astype(np.float32)
            out[f"kind{v}"] = cam.type
        out["scene"] = str(p.info.get("scene", ""))
        out["split"] = str(p.info.get("split", ""))
        return self.transform(out) if self.transform is not None else out


def load(path: str | os.PathLike) -> Dataset:
    """Open a dataset folder written by :func:`generate` (checks the format and version).

    A dataset from someone else is safe to open: ``dataset.json`` is a bounded regular file (no link), every
    pair id is a plain ``pair_NNNN`` name (no ``..``, no absolute path), and a pair folder or file that is a
    symbolic link counts as missing; every file of a pair is read only when bounded (see :mod:`cameras.safeio`).
    Any malformed manifest is one :class:`~renderer.errors.RendererError`.
    """
    p = Path(path)
    mpath = p / "dataset.json"
    if not os.path.lexists(mpath):
        raise RendererError(f"{p}: not a lincam stereo dataset (no dataset.json)")
    manifest = read_data_file(mpath, "dataset manifest", RendererError, follow_symlinks=False)
    if not isinstance(manifest, dict):
        raise RendererError(f"{mpath}: expected a JSON object, got {type(manifest).__name__}")
    if manifest.get("format") != FORMAT:
        raise RendererError(f"{mpath}: format {str(manifest.get('format'))[:60]!r}, expected {FORMAT!r}")
    version = manifest.get("version", 0)
    if isinstance(version, bool) or not isinstance(version, int):
        raise RendererError(f"{mpath}: `version` must be an integer, got {str(version)[:60]!r}")
    if version > FORMAT_VERSION:
        raise RendererError(f"{mpath}: format version {version} is newer than this lincam reads ({FORMAT_VERSION})")
    if not isinstance(manifest.get("settings", {}), dict):
        raise RendererError(f"{mpath}: `settings` must be an object")
    pairs = manifest.get("pairs")
    if not isinstance(pairs, list):
        raise RendererError(f"{mpath}: `pairs` must be a list of pair entries, got {type(pairs).__name__}")
    for k, e in enumerate(pairs):
        if not isinstance(e, dict) or not isinstance(e.get("id"), str) or not PAIR_ID.fullmatch(e["id"]):
            got = e.get("id") if isinstance(e, dict) else e
            raise RendererError(f"{mpath}: pair entry #{k + 1}: `id` must be a pair folder name such as pair_0000 "
                                f"(inside the dataset), got {str(got)[:80]!r}")
    return Dataset(p, manifest)

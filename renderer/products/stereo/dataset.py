"""Synthetic stereo datasets of linear cameras with exact ground truth (`lincam stereo`, `load`)."""

from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import shutil
import socket
import stat
import sys
import time
import zipfile
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property, partial
from itertools import product
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
import scenes
from cameras import LinearCamera
from cameras.atomic import TMP_TAG, fsync_dir, is_stale_tmp, mkdir_mode, owner_tag, remove_stale_tmps
from cameras.camfile import read_data_file, write_text_atomic
from cameras.epipolar import (
    algebraic_residuals,
    epipolar_conic,
    essential_matrix,
    fundamental_matrix,
    sampson_residuals,
)
from cameras.safeio import MAX_IMAGE_FILE, check_input, load_npz

from ...errors import DatasetBusyError, RendererError
from ...pipeline.executor import check_gpus, run_tasks
from ...pipeline.imageio import read_exr, read_pfm, to_srgb8, write_exr, write_flo, write_pfm, write_png
from ...pipeline.limits import check_render_size, check_seed
from ...pipeline.progress import Progress
from ...pipeline.render import film_channels, load_scene, scene_viewpoint
from ...pipeline.xmlscene import is_xml_scene, look_at_units
from ...plugins import set_camera
from ...plugins.variants import set_variant
from .freespace import cameras_in_free_space
from .rectified import (
    check_rectified_kind_pairs,
    middlebury_mask,
    pinhole_rectification,
    rectified_cameras,
    write_rectified,
)
from .truth import STATUS, VISIBLE, dense_ground_truth, opencv_calibration, ray_field

__all__ = ["FORMAT", "FORMAT_VERSION", "DEFAULT_SCENES", "generate", "generate_pair", "pair_plan", "load",
           "Dataset", "Pair", "pair_cameras", "ground_truth_matches", "pair_state", "DatasetLock", "LOCK_NAME",
           "COMPLETE_NAME", "PAIR_FILES"]

FORMAT = "lincam-stereo"
FORMAT_VERSION = 3
DEFAULT_SCENES = ("checker-room", "cornell-box", "street")
#: The writer's lock file in a dataset folder (holds the owner's pid, host, start time and command).
LOCK_NAME = "dataset.lock"
#: Written last into a pair's temporary folder, before the rename: its manifest entry, the settings that made
#: it and every file's size. A pair folder without it (or whose files disagree with it) is not complete.
COMPLETE_NAME = "complete.json"
#: The files of every pair (``epipolar.png`` too when the pair has matches).
PAIR_FILES = ("im0.exr", "im1.exr", "im0.png", "im1.png", "cam0.json", "cam1.json", "matches.npz",
              "epipolar.json", "mask0nocc.png", "gt0.exr", "gt1.exr", "depth0.pfm", "depth1.pfm", "status0.png",
              "status1.png")
#: The settings a rerun must repeat to extend or complete a dataset.
_SAME_SETTINGS = ("kinds", "scenes", "width", "height", "spp", "seed", "stride", "variant", "rectified", "rays", "flow",
                  "baseline", "baseline_in", "viewpoints", "kind_pairs", "kind_sampling", "split", "split_by")


#: Baseline defaults: a fraction of the viewing distance (``baseline_in="depth"``).
DEFAULT_BASELINE = (0.03, 0.08)
VIEWPOINTS = ("default", "random")


def _viewpoint(sc: scenes.Scene, rng: np.random.Generator, viewpoints: str) -> tuple[np.ndarray, np.ndarray]:
    """Eye and target of view 0: the scene's viewpoint jittered by 2 % of the distance (``default``), or an
    eye drawn uniformly in the scene's ``eye_region`` looking near its target (``random``)."""
    eye, target = np.array(sc.eye, dtype=float), np.array(sc.target, dtype=float)
    dist = np.linalg.norm(target - eye)
    if viewpoints == "random" and sc.eye_region is not None:
        lo, hi = (np.array(c, dtype=float) for c in sc.eye_region)
        new_eye = rng.uniform(lo, hi)
        # the target follows the eye sideways (a street is seen along its length), then turns a little
        target = target + (new_eye - eye) * np.array([1.0, 0.5, 0.0]) + rng.uniform(-0.05, 0.05, 3) * dist
        return new_eye, target
    return eye + rng.uniform(-0.02, 0.02, 3) * dist, target


def pair_cameras(scene: str, kinds: tuple[str, str], width: int, height: int, rng: np.random.Generator, *,
                 baseline: tuple[float, float] = DEFAULT_BASELINE, baseline_in: str = "depth",
                 viewpoints: str = "default", rectified: bool = False, with_rectification: bool = False
                 ) -> tuple[LinearCamera, LinearCamera, np.ndarray]:
    """Two overlapping cameras of the given kinds, and their relative pose.

    View 0 looks from the scene's viewpoint (``viewpoints="default"``: jittered by 2 % of the viewing
    distance; ``"random"``: anywhere in the scene's ``eye_region``). View 1 is view 0's camera moved by a
    random rigid motion: a baseline drawn uniformly in ``baseline`` (scene units, or fractions of the viewing
    distance with ``baseline_in="depth"``) and a turn of up to 3 degrees. With ``rectified`` (same-kind or mixed pairs
    of :data:`~renderer.products.stereo.rectified.RECTIFIED_KINDS`) view 1 is view 0 translated by the baseline:
    for pinholes along its image rows (``ex``), both retinas in one plane, rows parallel to the baseline, as in
    Middlebury's rectified pairs (view 1 to the right); for the other kinds along the line their rays share
    (``cameras.epipolar.stereo_partner``), and both views are then rectified with linear cameras
    (``cameras.epipolar.rectify``: the same maps on new retinas in one plane, rows = epipolar planes); for mixed
    pairs (two of those kinds) view 1 is its kind's camera placed like view 0 and moved to share a line with it
    (``stereo_partner(..., partner=)``).

    Returns (camera 0, camera 1, T) with ``T`` mapping camera 0's frame to camera 1's (``X1 = T X0``), and with
    ``with_rectification`` (and ``rectified``) a fourth item, the pair's ``cameras.epipolar.RectifiedPair``.
    """
    from scipy.spatial.transform import Rotation  # heavy: SciPy loads only when a pair is planned

    sc = scene_viewpoint(scene)  # a standard scene, or an XML file's sensor view (target at its median depth)
    eye, target = _viewpoint(sc, rng, viewpoints)
    dist = np.linalg.norm(target - eye)
    view = dict(sc.view)
    if is_xml_scene(scene):  # in the scene's units: a quarter of the viewing distance, as the standard scenes'
        def look_at(kind: str, *a: Any, **kw: Any) -> LinearCamera:
            return look_at_units(kind, *a, unit=dist / 4.0, **kw)
    else:
        look_at = cameras.look_at
    cam0 = look_at(kinds[0], eye, target, sc.up, fov=sc.fov, width=width, height=height, **view)
    base_dir = rng.normal(size=3)
    base_dir[2] *= 0.2
    base_dir /= np.linalg.norm(base_dir)
    b = rng.uniform(*baseline) * (dist if baseline_in == "depth" else 1.0)
    rot = Rotation.from_rotvec(rng.uniform(-1, 1, 3) * np.radians(3.0)).as_matrix()
    Wm = np.eye(4)
    if rectified:
        if cam0.type != "pinhole" or kinds[1] != kinds[0]:  # mixed pairs: view 1 placed like view 0, then moved
            partner = look_at(kinds[1], eye, target, sc.up, fov=sc.fov, width=width, height=height, **view) \
                if kinds[1] != kinds[0] else None
            rp, Wm = rectified_cameras(cam0, b, partner)
            out = (rp.cam0, rp.cam1, np.linalg.inv(Wm))
            return out + (rp,) if with_rectification else out
        Wm[:3, 3] = b * cam0.ex / np.linalg.norm(cam0.ex)
        cam1 = cam0.transformed(Wm)
        out = (cam0, cam1, np.linalg.inv(Wm))
        return out + (pinhole_rectification(cam0, cam1),) if with_rectification else out
    # camera 1 in world: its own kind's look-at camera, moved by the world motion W about the eye
    cam1_nominal = look_at(kinds[1], eye, target, sc.up, fov=sc.fov, width=width, height=height, **view)
    Wm[:3, :3] = rot
    Wm[:3, 3] = eye - rot @ eye + b * base_dir
    return cam0, cam1_nominal.transformed(Wm), np.linalg.inv(Wm)


def ground_truth_matches(scene_obj: Any, cam0: LinearCamera, cam1: LinearCamera,
                         stride: int = 1, truth: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Exact correspondences with occlusion: every ``stride``-th pixel centre of view 0 whose hit point is
    seen by view 1 (view 1's own ray through its projection hits that same point first).

    ``truth`` is view 0's :func:`renderer.products.stereo.truth.dense_ground_truth` (computed here, moving the
    scene's ``linear`` sensor, when not given). ``points`` are the float32 hit points (in float64);
    ``px0``/``px1`` their float64 projections, so the stored values satisfy the epipolar constraints to
    rounding; ``mask`` (H, W) marks the pixels of view 0.
    """
    if truth is None:
        truth = dense_ground_truth(scene_obj, cam0, cam1)
    keep = truth["status"] == VISIBLE
    grid = np.zeros_like(keep)
    grid[::stride, ::stride] = True
    keep &= grid
    points = truth["points"][keep]
    return {"px0": cam0.project(points), "px1": cam1.project(points), "points": points, "mask": keep}


def _epipolar_json(cam0: LinearCamera, cam1: LinearCamera, T: np.ndarray, m: dict[str, np.ndarray]) -> dict:
    F = fundamental_matrix(cam0, cam1)
    es = essential_matrix(cam0, cam1)
    out: dict[str, Any] = {"F": (F / np.linalg.norm(F)).tolist(), "E": (es.E / np.linalg.norm(es.E)).tolist(),
                           "K0": es.K0.tolist(), "K1": es.K1.tolist(), "M0": es.M0.tolist(), "M1": es.M1.tolist(),
                           "kinds": [cam0.kind, cam1.kind], "camera0_from_world": np.eye(4).tolist(),
                           "relative_pose": T.tolist(),
                           "note": "lift(u0) F lift(u1) = 0 for u = (px, py, 1); standard_lift(kind, K u) for E"}
    n = len(m["px0"])
    if n:
        # diagnostics on at most RESIDUAL_SAMPLE evenly spaced matches (every match satisfies F to rounding)
        pick = np.unique(np.linspace(0, n - 1, min(n, RESIDUAL_SAMPLE)).astype(int))
        p0, p1 = m["px0"][pick], m["px1"][pick]
        ra = algebraic_residuals(F, p0, p1)
        rs = sampson_residuals(F, p0, p1)
        a, b = es.lifts(p0, p1)
        re = np.abs(np.einsum("ni,ij,nj->n", a, es.E, b)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(es.E)
                                                            * np.linalg.norm(b, axis=1))
        out["residuals"] = {"F_algebraic_max": float(ra.max()), "F_algebraic_median": float(np.median(ra)),
                            "F_sampson_px_max": float(rs.max()), "E_algebraic_max": float(re.max()),
                            "matches": int(n), "evaluated": int(len(pick))}
    return out


#: How many matches (evenly spaced) the residuals of ``epipolar.json`` are evaluated on.
RESIDUAL_SAMPLE = 20000


def savez(path: str | os.PathLike, compresslevel: int | None = None, **arrays: np.ndarray) -> None:
    """``numpy.savez`` (``compresslevel=None``: stored, the default) or deflated at a chosen zlib level; readable
    by ``numpy.load``; flushed and synced before it is closed.

    A pair's ``matches.npz`` is stored uncompressed: its float64 coordinates deflate only to ~65 % (23 -> 15 MB
    at 640x480) at a cost of ~0.4 s a pair, 5 % of the pair's time (``benchmarks/bench_stereo.py``).
    """
    kind = zipfile.ZIP_STORED if compresslevel is None else zipfile.ZIP_DEFLATED
    with open(path, "wb") as fh:
        with zipfile.ZipFile(fh, "w", compression=kind, compresslevel=compresslevel) as zf:
            for name, a in arrays.items():
                with zf.open(f"{name}.npy", "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
        fh.flush()
        os.fsync(fh.fileno())


def _conic_pixels(C: np.ndarray, width: int, height: int, f: int, thickness: int) -> np.ndarray:
    """Boolean (height f, width f) mask of the conic ``u^T C u = 0``: the pixels of a grid enlarged ``f``
    times where its sign changes, dilated to ``thickness`` pixels (vectorized; no polyline tracing)."""
    from scipy.ndimage import binary_dilation  # heavy: SciPy loads only to draw epipolar curves

    xs = (np.arange(width * f) + 0.5) / f
    ys = (np.arange(height * f) + 0.5) / f
    X, Y = np.meshgrid(xs, ys)
    q = C[0, 0] * X * X + 2 * C[0, 1] * X * Y + 2 * C[0, 2] * X + C[1, 1] * Y * Y + 2 * C[1, 2] * Y + C[2, 2]
    s = q > 0
    m = np.zeros_like(s)
    m[:, :-1] |= s[:, :-1] != s[:, 1:]
    m[:-1, :] |= s[:-1, :] != s[1:, :]
    return binary_dilation(m, iterations=thickness // 2) if thickness > 1 else m


def _draw_cross(img: np.ndarray, p: np.ndarray, color: tuple[int, int, int], r: int, width: int = 1) -> None:
    """A cross of arm length ``r`` and line ``width``, with a dark outline so it shows on any background."""
    H, W = img.shape[:2]
    x, y = int(p[0]), int(p[1])
    for w, c in ((width + 2, (0, 0, 0)), (width, color)):
        h = w // 2
        rr = r + (w - width) // 2
        img[max(y - h, 0):max(min(y + h + 1, H), 0), max(x - rr, 0):max(min(x + rr + 1, W), 0)] = c
        img[max(y - rr, 0):max(min(y + rr + 1, H), 0), max(x - h, 0):max(min(x + h + 1, W), 0)] = c


def epipolar_picture(im0: np.ndarray, im1: np.ndarray, cam0: LinearCamera, cam1: LinearCamera, px0: np.ndarray,
                     px1: np.ndarray | None = None, min_width: int = 480) -> np.ndarray:
    """Both images side by side (8-bit), a few pixels marked in view 0 and their epipolar curves in view 1.

    Each pixel of view 0 gets its own colour, shared by its cross, its epipolar curve in view 1 and (when
    ``px1`` is given) the cross of its true match, which lies on that curve. Images narrower than
    ``min_width`` are enlarged by an integer factor (nearest neighbour) so that markers stay legible;
    marker sizes follow the picture's size.
    """
    f = max(1, int(np.ceil(min_width / max(im0.shape[1], 1))))
    a = np.repeat(np.repeat(to_srgb8(im0), f, axis=0), f, axis=1)
    b = np.repeat(np.repeat(to_srgb8(im1), f, axis=0), f, axis=1)
    F = fundamental_matrix(cam0, cam1)
    colors = [(255, 64, 64), (64, 255, 64), (80, 160, 255), (255, 220, 0), (255, 0, 255), (0, 255, 255)]
    r = max(4, a.shape[1] // 50)
    w = max(1, a.shape[1] // 400)
    for k, p in enumerate(px0):
        C = epipolar_conic(F, p)
        b[_conic_pixels(C, cam1.width, cam1.height, f, w + 2)] = (0, 0, 0)
        b[_conic_pixels(C, cam1.width, cam1.height, f, w)] = colors[k % len(colors)]
    for k, p in enumerate(px0):
        c = colors[k % len(colors)]
        _draw_cross(a, np.asarray(p) * f, c, r, w)
        if px1 is not None:
            _draw_cross(b, np.asarray(px1[k]) * f, c, r, w)
    gap = np.full((a.shape[0], 4 * f, 3), 32, dtype=np.uint8)
    return np.concatenate([a, gap, b], axis=1)


#: A pair folder's name: ``pair_`` and its index, at least four digits (``pair_0000``).
PAIR_ID = re.compile(r"pair_\d{4,}")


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
                        max_file_bytes=6 * (24 * W * H + 4096) + 2**16, follow_symlinks=False)

    @cached_property
    def epipolar(self) -> dict[str, Any]:
        return read_data_file(self.path / "epipolar.json", "epipolar file", RendererError, follow_symlinks=False)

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
        non-central cameras)."""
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


def _kind_pairs(kinds: Sequence[str]) -> list[tuple[str, str]]:
    return list(product(kinds, kinds))


SPLITS = ("train", "val", "test")


def pair_plan(settings: dict[str, Any], i: int) -> dict[str, Any]:
    """The manifest entry of pair ``i`` (id, scene, kinds, seed, split) before it is made.

    Kinds cycle through ``kind_pairs`` (default: every ordered pair of ``kinds``), or are drawn from them
    with ``kind_sampling="random"``; scenes cycle through ``scenes``, shifted by one after each full cycle of
    kind pairs so that every kind pair meets every scene, and ``random`` becomes the random scene of a seed
    drawn for the pair (``random:SEED``). With ``split = (train, val, test)`` fractions each pair
    is drawn into one split. Every draw uses its own RNG seeded by ``(seed, i, k)``.
    """
    seed = settings["seed"]
    kp = [tuple(p) for p in (settings.get("kind_pairs") or _kind_pairs(settings["kinds"]))]
    if settings.get("kind_sampling") == "random":
        k0, k1 = kp[int(np.random.default_rng([seed, i, 3]).integers(len(kp)))]
    else:
        k0, k1 = kp[i % len(kp)]
    # scenes cycle with a shift of one per full cycle of kind pairs, so that every kind pair meets every
    # scene (plain i % len(scenes) ties a kind pair to one scene when len(scenes) divides len(kind pairs)) and
    # every scene comes in turn (format 2's (i + i // K) % S stepped by two with one kind pair: every other scene)
    scene = settings["scenes"][(i % len(kp) + i // len(kp)) % len(settings["scenes"])]
    if scene == "random":
        scene = f"random:{int(np.random.default_rng([seed, i, 4]).integers(2**31 - 1))}"
    entry = {"id": f"pair_{i:04d}", "scene": scene, "kinds": [k0, k1], "seed": [seed, i]}
    if settings.get("split"):
        if settings.get("split_by", "pair") == "scene":
            entry["split"] = scene_split(settings, scene)
        else:
            u = np.random.default_rng([seed, i, 2]).random()
            entry["split"] = SPLITS[int(np.searchsorted(np.cumsum(settings["split"]), u, side="right").clip(0, 2))]
    return entry


def _apportion(fractions: Sequence[float], n: int) -> list[int]:
    """``n`` items shared out by ``fractions`` (largest remainders), each nonzero fraction given at least one
    item while ``n`` allows."""
    want = np.asarray(fractions, float) * n
    counts = np.floor(want).astype(int)
    for j in np.argsort(-(want - counts), kind="stable")[: n - counts.sum()]:
        counts[j] += 1
    for j in np.flatnonzero((np.asarray(fractions) > 0) & (counts == 0)):
        donor = int(np.argmax(counts))
        if counts[donor] > 1:
            counts[donor] -= 1
            counts[j] += 1
    return counts.tolist()


def scene_split(settings: dict[str, Any], scene: str) -> str:
    """The split of every pair of ``scene`` when a dataset is split by scene (``split_by="scene"``): no scene
    is in two splits, so a model is tested on scenes it never saw.

    The listed scenes (but ``random``) are shared out by the split fractions, each nonzero fraction getting at
    least one scene while there are enough, in an order drawn from the dataset's seed; each random scene
    (``random:SEED``, one per pair) is a scene of its own, drawn into a split by its seed.
    """
    fractions, seed = settings["split"], settings["seed"]
    listed = sorted({s for s in settings["scenes"] if s != "random"})
    if scene not in listed:  # random:SEED
        u = np.random.default_rng([seed, 5, zlib.crc32(scene.encode())]).random()
        return SPLITS[int(np.searchsorted(np.cumsum(fractions), u, side="right").clip(0, 2))]
    order = [listed[j] for j in np.random.default_rng([seed, 6]).permutation(len(listed))]
    bounds = np.cumsum(_apportion(fractions, len(listed)))
    return SPLITS[int(np.searchsorted(bounds, order.index(scene), side="right").clip(0, 2))]


def _mono8(mask: np.ndarray) -> np.ndarray:
    return np.asarray(mask, dtype=np.uint8)[:, :, None]


def _pair_tmpdir(outp: Path, pid: str) -> Path:
    """A new temporary folder for pair ``pid`` (umask-honouring mode), named after its writer (host, pid)."""
    for _ in range(100):
        tmp = outp / f".tmp-{pid}{TMP_TAG}-{owner_tag()}-{os.urandom(4).hex()}"
        try:
            tmp.mkdir(0o777)
        except FileExistsError:
            continue
        except OSError as e:
            raise type(e)(e.errno, f"cannot create a folder in {outp}: {e.strerror}", str(outp)) from None
        return tmp
    raise RendererError(f"{outp}: cannot create a temporary pair folder")  # pragma: no cover


def _finalize_pair(tmp: Path, final: Path, entry: dict[str, Any], settings: dict[str, Any]) -> bool:
    """Check that ``tmp`` holds a whole pair, write its complete-marker, flush and rename it to ``final``.

    Returns False (and removes ``tmp``) when another writer's pair is already in place.

    Raises
    ------
    RendererError
        A file is missing or empty (e.g. the temporary folder was removed under this writer).
    """
    need = PAIR_FILES + (("epipolar.png",) if entry.get("matches") else ())
    if settings.get("rectified"):
        need += ("disp0.pfm", "calib.txt")
    if settings.get("rays"):
        need += ("rays0.npz", "rays1.npz")
    if settings.get("flow"):
        need += ("flow0.flo", "flow1.flo")
    files = {}
    for name in need:
        try:
            files[name] = (tmp / name).stat().st_size
        except OSError:
            files[name] = 0
    for extra in sorted(tmp.iterdir()):  # optional files (calib{v}.json of pinhole views) are recorded too
        if extra.is_file() and extra.name not in files:
            files[extra.name] = extra.stat().st_size
    bad = sorted(n for n, size in files.items() if size == 0)
    if bad:
        raise RendererError(f"{final.name}: the temporary folder {tmp.name} lost files ({', '.join(bad)}); "
                            "was it removed by another program?")
    for name in files:
        fd = os.open(tmp / name, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    record = {"entry": entry, "settings": {k: settings.get(k) for k in _SAME_SETTINGS}, "files": files}
    write_text_atomic(tmp / COMPLETE_NAME, json.dumps(record, indent=1) + "\n", parents=False)
    fsync_dir(tmp)
    if final.is_dir():
        shutil.rmtree(tmp, ignore_errors=True)
        return False
    try:
        os.rename(tmp, final)
    except OSError as e:
        if e.errno in (errno.EEXIST, errno.ENOTEMPTY):
            shutil.rmtree(tmp, ignore_errors=True)
            return False
        raise
    fsync_dir(final.parent)
    return True


def pair_state(folder: str | os.PathLike) -> tuple[str, Any]:
    """Whether a pair folder is whole: ``("complete", record)``, ``("legacy", None)`` (all files, written by
    a lincam without complete-markers), ``("absent", None)`` or ``("incomplete", reason)``."""
    f = Path(folder)
    try:
        st = os.lstat(f)
    except OSError:
        return "absent", None
    if stat.S_ISLNK(st.st_mode):
        return "incomplete", "a symbolic link, not a pair folder"
    if not stat.S_ISDIR(st.st_mode):
        return "absent", None

    def regular(name: str) -> os.stat_result | None:
        try:
            s = os.lstat(f / name)
        except OSError:
            return None
        return s if stat.S_ISREG(s.st_mode) else None

    marker = f / COMPLETE_NAME
    if os.path.lexists(marker):
        try:
            rec = read_data_file(marker, COMPLETE_NAME, RendererError, follow_symlinks=False)
            files, entry = rec["files"], rec["entry"]
            if not isinstance(files, dict) or not isinstance(entry, dict) or entry.get("id") != f.name:
                raise TypeError("not a complete-marker of this pair")
            if any(not isinstance(n, str) or "/" in n or n in ("", ".", "..") for n in files):
                raise TypeError("a file name outside the pair folder")
            wrong = [n for n, size in files.items() if (r := regular(n)) is None or r.st_size != size]
        except (RendererError, KeyError, TypeError, AttributeError):
            return "incomplete", f"unreadable {COMPLETE_NAME}"
        if wrong:
            return "incomplete", f"missing or changed: {', '.join(sorted(wrong))}"
        return "complete", rec
    missing = [n for n in PAIR_FILES if (r := regular(n)) is None or r.st_size == 0]
    if missing:
        return "incomplete", f"missing: {', '.join(missing)}"
    return "legacy", None


class DatasetLock:
    """The one-writer lock of a dataset folder: an exclusive ``flock`` on ``dataset.lock``.

    The kernel drops the lock when its owner dies (kill -9, crash, reboot), so a dead owner's dataset is
    taken over without any guessing; a live owner's is refused with a :class:`DatasetBusyError` naming its
    pid, host, start time and command (which the owner writes into the file when it takes the lock).
    """

    def __init__(self, folder: str | os.PathLike, command: str = "") -> None:
        self.path = Path(folder) / LOCK_NAME
        self.command = command
        self.fd: int | None = None

    def __enter__(self) -> DatasetLock:
        try:
            # never through a link (it would lock and overwrite its target); only a regular file is the lock
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY, 0o666)
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                raise OSError(errno.EEXIST, "it is not a regular file")
        except OSError as e:
            if e.errno == errno.ELOOP:
                raise FileExistsError(errno.EEXIST, f"cannot create {self.path}: it is a symbolic link; a dataset's "
                                      "lock is a regular file (remove the link)", str(self.path)) from None
            raise type(e)(e.errno, f"cannot create {self.path}: {e.strerror}", str(self.path)) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            owner = b""
            try:
                owner = os.pread(fd, 4096, 0)
            except OSError:
                pass
            os.close(fd)
            if e.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise type(e)(e.errno, f"cannot lock {self.path}: {e.strerror}", str(self.path)) from None
            try:
                o = json.loads(owner.decode() or "{}")
                who = (f"pid {o.get('pid')} on {o.get('host')} since {o.get('started')}"
                       + (f" ({o['command']})" if o.get("command") else ""))
            except (ValueError, UnicodeDecodeError, AttributeError):
                who = "another process"
            raise DatasetBusyError(f"{self.path.parent}: dataset is being written by {who}; wait for it to "
                                   "finish (or stop it) and rerun, or use another --out") from None
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": self.command}
        data = (json.dumps(info) + "\n").encode()
        try:  # over the previous owner's text, then cut: reuses its block (works on a full disk too)
            os.pwrite(fd, data, 0)
            os.ftruncate(fd, len(data))
        except OSError as e:
            os.close(fd)
            raise type(e)(e.errno, f"cannot write {self.path}: {e.strerror}", str(self.path)) from None
        self.fd = fd
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.fd is not None:  # the owner text stays; it is read only while someone holds the lock
            os.close(self.fd)  # releases the lock
            self.fd = None


def _remove_leftovers(outp: Path) -> None:
    """Remove stale temporary pair folders: this host's, of processes that are gone (never a live writer's);
    folders of an older lincam (no writer in the name) when untouched for a day."""
    remove_stale_tmps(outp, prefix=".tmp-")
    for p in outp.glob(".tmp-*"):
        if TMP_TAG not in p.name and not is_stale_tmp(p.name):
            try:
                if time.time() - p.stat().st_mtime > 86400:
                    shutil.rmtree(p, ignore_errors=True)
            except OSError:
                pass


def generate_pair(out: str | os.PathLike, i: int, settings: dict[str, Any]) -> dict[str, Any]:
    """Render pair ``i`` of a dataset into a temporary folder and rename it into place (one task).

    Everything random comes from ``default_rng([seed, i])``, so the result does not depend on which
    process or machine runs it. The scene is loaded once; the sensor moves from view to view. The renders
    are RGB only: the ground truth is cast exactly at pixel centres (:func:`dense_ground_truth`). Returns the
    manifest entry (with ``matches`` and ``seconds``); a pair folder that already exists is left alone
    (``skipped``).
    """
    if mi.variant() is None:
        set_variant(settings.get("worker_variant"))
    outp = Path(out)
    entry = pair_plan(settings, i)
    pid, scene, (k0, k1), seed = entry["id"], entry["scene"], entry["kinds"], settings["seed"]
    final = outp / pid
    if final.is_dir():
        return dict(entry, skipped=True)
    width, height, spp, stride = settings["width"], settings["height"], settings["spp"], settings["stride"]
    t0 = time.perf_counter()
    rng = np.random.default_rng([seed, i])
    rectified = bool(settings.get("rectified"))
    plan = partial(pair_cameras, scene, (k0, k1), width, height,
                   baseline=tuple(settings.get("baseline") or DEFAULT_BASELINE),
                   baseline_in=settings.get("baseline_in", "depth"),
                   viewpoints=settings.get("viewpoints", "default"), rectified=rectified,
                   with_rectification=rectified)
    cams = plan(rng)
    cam0, cam1, T = cams[:3]
    tmp = _pair_tmpdir(outp, pid)
    try:
        rgbs, truth = [], []
        # one scene for the pair: the sensor moves from view to view (no second load, the kernel is reused)
        sc = load_scene(scene, cam0, spp=spp)
        # both views' rays must start in free space: else seeded redraws, then smaller retinas (freespace.py)
        cams, entry["free_space"] = cameras_in_free_space(
            sc, cams, lambda k: plan(np.random.default_rng([seed, i, 7, k])), reference=scene_viewpoint(scene).eye)
        cam0, cam1, T = cams[:3]
        for view, (cam, other) in enumerate(((cam0, cam1), (cam1, cam0))):
            render_seed = int(rng.integers(0, 2**31 - 1))
            set_camera(sc.sensors()[0], cam)
            mi.render(sc, spp=spp, seed=render_seed)
            rgb = film_channels(sc.sensors()[0].film())["rgb"]
            rgbs.append(rgb)
            write_exr(tmp / f"im{view}.exr", {"rgb": rgb}, {"camera": json.dumps(cam.to_dict()),
                                                              "settings": json.dumps({"spp": spp, "seed": render_seed,
                                                                                      "scene": scene})})
            write_png(tmp / f"im{view}.png", rgb)
            cameras.save_camera(cam, tmp / f"cam{view}.json")
            gt = dense_ground_truth(sc, cam, other)
            truth.append(gt)
            planes = {"depth": gt["depth"], **({"zdepth": gt["zdepth"]} if "zdepth" in gt else {}),
                      "points.X": gt["points"][..., 0], "points.Y": gt["points"][..., 1],
                      "points.Z": gt["points"][..., 2], "corr.X": gt["corr"][..., 0], "corr.Y": gt["corr"][..., 1],
                      "status": gt["status"].astype(np.float32)}
            write_exr(tmp / f"gt{view}.exr", planes, {"camera": json.dumps(cam.to_dict()),
                                                       "status_codes": json.dumps(STATUS)})
            write_pfm(tmp / f"depth{view}.pfm", gt["depth"])
            write_png(tmp / f"status{view}.png", _mono8(gt["status"]), linear=False)
            calib = opencv_calibration(cam)
            if calib is not None:
                write_text_atomic(tmp / f"calib{view}.json", json.dumps(calib, indent=1) + "\n")
            if settings.get("rays"):
                rf = ray_field(cam)
                np.savez_compressed(tmp / f"rays{view}.npz", **rf)
            if settings.get("flow"):  # the correspondences as optical flow, for pairs no row-searching matcher can use
                centres = np.stack(np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5), axis=2)
                write_flo(tmp / f"flow{view}.flo", gt["corr"] - centres)
        del sc  # free the scene before the next pair loads its own (see docs/kernel-reuse.md)
        m = ground_truth_matches(None, cam0, cam1, stride, truth=truth[0])
        rev = ground_truth_matches(None, cam1, cam0, stride, truth=truth[1])
        for view in (0, 1):  # one grey channel, 0 / 128 / 255 (invalid / occluded / visible) as MiddEval3
            write_png(tmp / f"mask{view}nocc.png", _mono8(middlebury_mask(truth[view]["status"])), linear=False)
        savez(tmp / "matches.npz", px0=m["px0"], px1=m["px1"], points=m["points"], view1_px1=rev["px0"],
              view1_px0=rev["px1"], view1_points=rev["points"])
        if rectified:  # disp0/disp1, the masks again (epipoles), calib.txt, rows.npz, rectification.json
            b = float(-T[:3, 3] @ cams[3].e_s)  # signed along the rows: view 0's in-plane centres + b e_s = view 1's
            entry["rectification"] = write_rectified(tmp, cams[3], truth, b, cam0.type == "pinhole")
        ep = _epipolar_json(cam0, cam1, T, m)
        write_text_atomic(tmp / "epipolar.json", json.dumps(ep, indent=1) + "\n")
        if len(m["px0"]):
            pick = np.random.default_rng([seed, i, 1]).choice(len(m["px0"]), min(6, len(m["px0"])), replace=False)
            pic = epipolar_picture(rgbs[0], rgbs[1], cam0, cam1, m["px0"][pick], m["px1"][pick])
            write_png(tmp / "epipolar.png", pic, linear=False)
        if not _finalize_pair(tmp, final, dict(entry, matches=int(len(m["px0"]))), settings):
            return dict(entry, skipped=True)  # another worker finished the same pair meanwhile (a retried task)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    res = ep.get("residuals", {})
    return dict(entry, matches=int(len(m["px0"])), seconds=round(time.perf_counter() - t0, 3),
                F_residual=res.get("F_algebraic_max"))


def dataset_readme(settings: dict[str, Any]) -> str:
    """The ``README.md`` written into every dataset: files, codes and conventions (format version 3)."""
    codes = "\n".join(f"| {k} | {v} |" for k, v in STATUS.items())
    rect = ("\n- `disp0.pfm`, `disp1.pfm`: disparities of both views, `x0 - x1` in pixels (MiddEval3: `x_left = "
            "x_right + d`) at every hit pixel (`inf` where none), rows shared: `corr0.x = x - disp0`, "
            "`corr1.x = x + disp1`. `calib.txt`: Middlebury 2014 calibration (pinholes: `Z = baseline * f / "
            "(d + doffs)`; other families: no `cam0`/`cam1`, `f` per row in `rows.npz`). `rows.npz`: the per-row "
            "model (`f`, `s0`, `pixel_size`, `shift`, `baseline`, `doffs`, ...); depth along the ray: "
            "`tau = f B / (d + doffs) - f h`, `g = (x h - s0) / (f h)` (view 1: `((x + shift) h - s0 - B) / (f h)`), "
            "`depth = tau sqrt(1 + g^2)`. Mixed pairs (two kinds, `mixed` in `rows.npz`; no `f`, `doffs` in "
            "calib.txt): `a0 = x h`, `a1 = a0 - h (d - shift)`, `g_v = (a_v w_v - s_v) / (-t_v)` with "
            "`Q_v = (s_v, t_v, w_v)` (`rows.npz` `Q0`, `Q1`), `tau = (a0 - a1) / (g1 - g0)`; the masks are 0 "
            "within 2 px of each row's epipole. `rectification.json`: family, case, shared line; the rectified "
            "views are linear cameras (`linear: true`, `resampled: false`)."
            if settings.get("rectified") else "")
    rays = ("\n- `rays0.npz`, `rays1.npz`: `origins`, `directions` (H, W, 3), each view's rays at pixel centres."
            if settings.get("rays") else "")
    rays += ("\n- `flow0.flo`, `flow1.flo`: `corr - pixel centre` of each view as optical flow (Middlebury `.flo`: "
             "float32 202021.25, int32 width, height, then rows of u, v; 1e10 where not visible in both)."
             if settings.get("flow") else "")
    return f"""# lincam stereo dataset (format version {FORMAT_VERSION})

Made by lincam {cameras.__version__}; settings in `dataset.json` (`settings`), one entry per pair in
`pairs` (scene, kinds, seed{', split' if settings.get('split') else ''}). A `pair_NNNN/` folder is renamed into
place when complete.

## Files of a pair (v = 0, 1)

- `im{{v}}.exr` (float32 linear RGB; header `lincam:camera`, `lincam:settings`), `im{{v}}.png` (sRGB preview).
- `cam{{v}}.json`: the linear camera (4x4 admissible `map` and retina `origin`, `ex`, `ey`; world coordinates).
- `calib{{v}}.json` (pinholes only): OpenCV `K`, `R`, `t`, zero `dist`; `x_cam = R X + t`, `(u, v, 1) ~ K x_cam`,
  pixel centres at integers.
- `gt{{v}}.exr`: exact ground truth at pixel centres, cast with the view's own rays (float32):
  `depth.Z` (distance along the ray from the retina, `inf` where no hit), `zdepth` (pinholes: OpenCV z),
  `points.X/Y/Z` (world hit point, `nan` where none), `corr.X/Y` (continuous pixel coordinates of that
  point in the other view, `nan` unless visible there), `status` (codes below).
- `depth{{v}}.pfm`: `depth.Z` as PFM (Middlebury's format; `inf` = no hit). `status{{v}}.png`: the status codes.
- `matches.npz`: sparse exact matches, float64: `px0`, `px1`, `points` from view 0's pixel centres and
  `view1_px1`, `view1_px0`, `view1_points` from view 1's (every `stride`-th pixel, visible in both).
- `mask0nocc.png`, `mask1nocc.png`: single-channel 8-bit, MiddEval3's values: 255 where the view's pixel is visible
  in the other view (same point, same side of its surface), 128 occluded or outside it, 0 invalid (no hit).
- `epipolar.json`: 6x6 fundamental `F` (`lift(u0)^T F lift(u1) = 0`), essential `E`, `K0`, `K1`, `M0`, `M1`,
  relative pose (`X1 = T X0`), residuals on the ground truth; `epipolar.png`: a few matches and their
  epipolar curves.{rect}{rays}

## Pixel coordinates

Pixel (i, j) (column i, row j) covers [i, i + 1) x [j, j + 1); its centre is (i + 0.5, j + 0.5). Arrays are
indexed [row, column].

## Status codes (`status{{v}}`, uint8)

| code | meaning |
| --- | --- |
{codes}

## Loading

```python
from renderer.products.stereo import StereoDataset
ds = StereoDataset("path/to/this/folder")   # len(ds), ds[i] -> dict of arrays, ds.camera(i, v)
```
"""


def _check_options(kinds: list[str], kind_pairs: list[tuple[str, str]] | None, baseline: tuple[float, ...],
                   baseline_in: str, viewpoints: str, rectified: bool, split: tuple[float, ...] | None,
                   kind_sampling: str, explicit_kinds: bool = False) -> None:
    bad = [k for k in kinds + [k for p in (kind_pairs or []) for k in p] if k not in cameras.VIEW_KINDS]
    if bad:
        raise RendererError(f"`kinds`: unknown kind {bad[0]!r}; valid: {', '.join(cameras.VIEW_KINDS)}")
    if kind_pairs is not None and explicit_kinds:
        raise RendererError("`kind_pairs` and `kinds`: give one of them (kind_pairs lists the ordered pairs itself)")
    if kind_pairs is not None and (not kind_pairs or any(len(p) != 2 for p in kind_pairs)):
        raise RendererError(f"`kind_pairs`: expected ordered pairs of kinds such as two-slit/pencil, got {kind_pairs}")
    if baseline_in not in ("depth", "scene"):
        raise RendererError(f"`baseline_in`: expected 'depth' (fractions of the viewing distance) or 'scene' "
                            f"(scene units), got {baseline_in!r}")
    if len(baseline) != 2:
        raise RendererError(f"`baseline`: expected MIN,MAX (two numbers), got {','.join(f'{x:g}' for x in baseline)}")
    lo, hi = baseline
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
        raise RendererError(f"`baseline`: expected MIN,MAX with 0 < MIN <= MAX, got {lo},{hi}")
    if baseline_in == "depth" and hi > 1:
        raise RendererError(f"`baseline`: a baseline relative to the depth must be at most 1 (the viewing distance), "
                            f"got {hi}; give scene units with --baseline-in scene (baseline_in='scene')")
    if viewpoints not in VIEWPOINTS:
        raise RendererError(f"`viewpoints`: expected one of {', '.join(VIEWPOINTS)}, got {viewpoints!r}")
    if kind_sampling not in ("cycle", "random"):
        raise RendererError(f"`kind_sampling`: expected 'cycle' or 'random', got {kind_sampling!r}")
    if rectified:  # same-kind pairs of RECTIFIED_KINDS only, refused before any work with the reason
        check_rectified_kind_pairs(kind_pairs if kind_pairs is not None else _kind_pairs(kinds))
    if split is not None:
        if len(split) != 3 or not all(np.isfinite(x) and x >= 0 for x in split) or abs(sum(split) - 1) > 1e-9:
            raise RendererError(f"`split`: expected three fractions TRAIN,VAL,TEST >= 0 summing to 1, got {split}")


def generate(out: str | os.PathLike, *, pairs: int = 4, kinds: Sequence[str] | None = None,
             scene_names: Sequence[str] | None = None, width: int = 320, height: int = 240, spp: int = 64,
             seed: int = 0, stride: int = 1, command: str | None = None, stream: Any = None,
             variant: str | None = None, executor: str | None = None, address: str | None = None,
             workers: int | None = None, gpus_per_task: float = 0.0, rectified: bool = False, rays: bool = False,
             flow: bool = False,
             baseline: tuple[float, float] | None = None, baseline_in: str = "depth", viewpoints: str = "default",
             kind_pairs: Sequence[Sequence[str]] | None = None, kind_sampling: str = "cycle",
             split: Sequence[float] | None = None, split_by: str = "pair") -> Dataset:
    """Write (or complete) a dataset of ``pairs`` stereo pairs under ``out``; see docs/stereo-format.md.

    Pair ``i`` uses the RNG seeded by ``(seed, i)``; its kinds cycle through all ordered pairs of ``kinds``
    (or ``kind_pairs``; drawn at random with ``kind_sampling="random"``) and its scene through
    ``scene_names`` (``random``: a new random scene per pair). ``baseline`` = (MIN, MAX) in fractions of the
    viewing distance (``baseline_in="depth"``, default 0.03-0.08) or scene units (``"scene"``);
    ``viewpoints="random"`` draws view 0's eye in the scene's eye region; ``rectified`` makes rectified pairs
    of the stereo-compatible families (pinhole, two-slit, pushbroom, pencil same-kind pairs) in Middlebury's
    layout (``disp0.pfm``, ``disp1.pfm``, ``calib.txt``, ``rows.npz``); ``rays`` writes each view's ray field;
    ``flow`` each view's correspondences as Middlebury ``.flo`` optical flow; ``split`` = (train, val, test)
    fractions assigns each pair to a split in the manifest, each pair on its own (``split_by="pair"``) or
    every pair of a scene to one split (``"scene"``, :func:`scene_split`).

    A finished pair folder is skipped on a rerun; each pair is written into a temporary folder, given a
    complete-marker (``complete.json``) and renamed into place, and ``dataset.json`` is rebuilt from the
    complete pair folders and rewritten atomically after each pair, so an interrupted run leaves no half pair.
    One writer at a time: the run holds :class:`DatasetLock` (a second run on the same folder gets
    :class:`~renderer.errors.DatasetBusyError`; a killed run's lock is released by the kernel). Other
    settings, fewer ``pairs`` than the dataset has, or a dataset of another format version are refused.
    ``executor="ray"`` runs one Ray task per pair (see :mod:`renderer.pipeline.executor`); otherwise the pairs are
    made in this process.
    """
    stream = stream or sys.stdout
    explicit_kinds = kinds is not None
    kinds = list(kinds or (["pinhole"] if rectified else cameras.VIEW_KINDS))
    kp = [tuple(p) for p in kind_pairs] if kind_pairs is not None else None
    baseline = tuple(float(x) for x in (baseline or DEFAULT_BASELINE))
    split = tuple(float(x) for x in split) if split is not None else None
    _check_options(kinds, kp, baseline, baseline_in, viewpoints, rectified, split, kind_sampling, explicit_kinds)
    if split_by not in ("pair", "scene"):
        raise RendererError(f"`split_by`: expected 'pair' or 'scene', got {split_by!r}")
    if split_by == "scene" and split is None:
        raise RendererError("`split_by`: 'scene' needs `split` fractions (--split TRAIN,VAL,TEST)")
    scene_names = list(scene_names or DEFAULT_SCENES)
    bad = [s for s in scene_names if not scenes.is_standard(s) and not Path(s).is_file()]
    if bad:
        raise RendererError(f"`scenes`: unknown scene {bad[0]!r}: not a standard scene ({', '.join(scenes.SCENES)}) "
                            "and not a Mitsuba XML file")
    scene_names = [s if scenes.is_standard(s) else str(Path(s).resolve()) for s in scene_names]
    if pairs <= 0:
        raise RendererError(f"`pairs`: expected a positive number, got {pairs}")
    if executor not in (None, "ray"):
        raise RendererError(f"`executor`: expected 'ray' (or none for this process), got {executor!r}")

    check_seed(seed, "`seed`")
    check_render_size(width, height, spp, what="stereo view")
    if executor == "ray":
        check_gpus(gpus_per_task, address, "`gpus_per_task`")
    if not isinstance(stride, int) or not 1 <= stride <= min(width, height):
        raise RendererError(f"`stride`: expected an integer in [1, {min(width, height)}] (at most the image's "
                            f"smaller side, {width}x{height}), got {stride!r}")
    v = set_variant(variant) if executor is None else (variant or "per-worker")
    # an XML scene that Mitsuba cannot load, or whose sensor no linear camera can match, is refused here,
    # before anything is written (each pair would fail the same way)
    for s in scene_names:
        if not scenes.is_standard(s):
            if viewpoints == "random":
                raise RendererError(f"`viewpoints`: 'random' needs a scene with an eye region (the standard scenes); "
                                    f"the XML scene {s!r} has none: use viewpoints='default'")
            k0, k1 = (kp or _kind_pairs(kinds))[0]
            pair_cameras(s, (k0, k1), width, height, np.random.default_rng(0), baseline=baseline,
                         baseline_in=baseline_in, rectified=rectified)
    outp = Path(out)
    mkdir_mode(outp)
    settings = {"pairs": pairs, "kinds": kinds, "scenes": scene_names, "width": width, "height": height, "spp": spp,
                "seed": seed, "stride": stride, "variant": v, "rectified": bool(rectified), "rays": bool(rays),
                "flow": bool(flow),
                "baseline": list(baseline), "baseline_in": baseline_in, "viewpoints": viewpoints,
                "kind_pairs": [list(p) for p in kp] if kp else None, "kind_sampling": kind_sampling,
                "split": list(split) if split else None, "split_by": split_by if split else None}
    with DatasetLock(outp, command or "renderer.products.stereo.generate"):
        _remove_leftovers(outp)
        entries = _resume(outp, settings, stream)
        manifest = {"format": FORMAT, "version": FORMAT_VERSION,
                    "generator": command or "renderer.products.stereo.generate",
                    "lincam_version": cameras.__version__, "settings": settings, "pairs": []}
        mpath = outp / "dataset.json"
        write_text_atomic(outp / "README.md", dataset_readme(settings))

        def write_manifest() -> None:
            manifest["pairs"] = [entries[k] for k in sorted(entries)]
            write_text_atomic(mpath, json.dumps(manifest, indent=1) + "\n")

        for pid in sorted(entries):
            print(f"[{int(pid[5:]) + 1}/{pairs}] {pid} exists, skipped", file=stream, flush=True)
        # the plan is lazy: pair i is planned when it is about to be made, so a dataset of 10^11 pairs starts at
        # once in flat memory (the pairs already made are those of `entries`, all below `pairs`)
        todo = (i for i in range(pairs) if f"pair_{i:04d}" not in entries)
        t_start = time.perf_counter()
        done = 0

        bar = Progress(pairs - len(entries), "pairs", records=False)
        worker_settings = dict(settings, worker_variant=variant)
        if executor == "ray":
            results = run_tasks(generate_pair, ((str(outp), i, worker_settings) for i in todo), address=address,
                                workers=workers, gpus_per_task=gpus_per_task, stream=stream)
        else:
            results = (generate_pair(outp, i, worker_settings) for i in todo)
        try:
            for entry in results:
                skipped = entry.pop("skipped", False)
                if skipped:  # finished by another worker: take its record
                    state, rec = pair_state(outp / entry["id"])
                    if state == "complete":
                        entry = dict(rec["entry"])
                entries[entry["id"]] = {k: entry[k] for k in ENTRY_KEYS if k in entry}
                write_manifest()
                done += not skipped
                bar.update()
                if not skipped:
                    bar.write(f"{bar.tag()} {entry['id']} {entry['scene']} {entry['kinds'][0]}/"
                              f"{entry['kinds'][1]}: {entry['matches']} matches, F residual "
                              f"{entry.get('F_residual') or float('nan'):.1e}, {entry['seconds']:.1f} s", file=stream)
        except BaseException:
            bar.close()
            try:  # keep the manifest of the pairs made so far (it can be rebuilt from the folders anyway)
                write_manifest()
            except OSError:
                pass
            raise
        bar.close()
        write_manifest()
        _remove_leftovers(outp)  # left by a worker that died mid-pair (its task was retried)
    total = time.perf_counter() - t_start
    if done:
        print(f"{done} pairs in {total:.1f} s ({60 * done / total:.1f} pairs/min)", file=stream)
    return load(outp)


#: The keys of a pair's manifest entry.
ENTRY_KEYS = ("id", "scene", "kinds", "seed", "split", "matches", "rectification", "free_space")


def _entry(e: dict[str, Any], pid: str) -> dict[str, Any]:
    """A manifest entry taken from a pair folder: its known keys only, its id the folder's own name."""
    return dict({k: e[k] for k in ENTRY_KEYS if k in e}, id=pid)


def _resume(outp: Path, settings: dict[str, Any], stream: Any) -> dict[str, dict]:
    """The manifest entries of the complete pairs already in ``outp``, rebuilt from the pair folders.

    Refuses other settings than those of the existing dataset (from ``dataset.json`` or, without it, the
    pairs' complete-markers), and ``pairs`` fewer than the dataset has. Incomplete pair folders are removed
    (the caller holds the dataset lock; other writers only ever rename complete folders into place).
    """
    mpath = outp / "dataset.json"
    now = {k: settings[k] for k in _SAME_SETTINGS}
    old_entries: dict[str, dict] = {}
    if mpath.exists():
        old = read_data_file(mpath, "dataset manifest", RendererError)
        if not isinstance(old, dict) or old.get("format") != FORMAT or not isinstance(old.get("settings"), dict):
            raise RendererError(f"{mpath}: not a lincam stereo manifest (expected format {FORMAT!r}); remove it "
                                "to rebuild it from the pair folders, or use a new --out")
        if old.get("version") != FORMAT_VERSION:
            raise RendererError(f"{outp}: a dataset of format version {old.get('version')}, this lincam writes "
                                f"version {FORMAT_VERSION} (dense ground truth); use a new --out")
        prev = {k: old["settings"].get(k) for k in _SAME_SETTINGS}
        if prev != now:
            diff = {k: prev[k] for k in _SAME_SETTINGS if prev[k] != now[k]}
            raise RendererError(f"{outp}: an existing dataset with other settings ({diff}, now "
                                f"{ {k: now[k] for k in diff} }); use a new --out")
        old_entries = {p["id"]: p for p in old.get("pairs", []) if isinstance(p, dict) and "id" in p}
    entries: dict[str, dict] = {}
    ids = set()
    for f in sorted(outp.glob("pair_*")):
        if not PAIR_ID.fullmatch(f.name) or f.name != f"pair_{int(f.name[5:]):04d}":
            continue
        if os.path.islink(f):  # never followed: the link goes, whatever it points to stays
            print(f"{f.name}: a symbolic link, not a pair folder; removed to be made again", file=stream, flush=True)
            f.unlink()
            continue
        if not f.is_dir():
            continue
        state, info = pair_state(f)
        if state == "incomplete":
            print(f"{f.name}: incomplete ({info}), removed to be made again", file=stream, flush=True)
            shutil.rmtree(f)
            continue
        if state == "complete":
            prev = {k: info.get("settings", {}).get(k) for k in _SAME_SETTINGS}
            if prev != now:
                raise RendererError(f"{f}: a pair made with other settings ({prev}); use a new --out")
            entries[f.name] = _entry(info["entry"], f.name)
        else:  # legacy: complete files, no marker (an older lincam); take the entry from the manifest
            i = int(f.name[5:])
            e = old_entries.get(f.name) or pair_plan(settings, i)
            if "matches" not in e:
                W, H = settings["width"], settings["height"]
                z = load_npz(f / "matches.npz", "matches file", 24 * W * H, RendererError,
                             max_file_bytes=6 * (24 * W * H + 4096) + 2**16, follow_symlinks=False)
                e = dict(e, matches=int(len(z.get("px0", ()))))
            entries[f.name] = _entry(e, f.name)
        ids.add(int(f.name[5:]))
    if ids and max(ids) >= settings["pairs"]:
        raise RendererError(f"{outp}: the dataset has {max(ids) + 1} pairs, more than --pairs {settings['pairs']}; "
                            f"pass --pairs {max(ids) + 1} or more, or use a new --out")
    return entries

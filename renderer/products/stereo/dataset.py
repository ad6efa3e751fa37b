"""Synthetic stereo datasets of linear cameras with exact ground truth (`lincam stereo`, `load`): generation.

:func:`generate` makes (or completes) a dataset and :func:`generate_pair` one pair (one task); the parts live
beside this module: :mod:`.plan` (settings, kinds, viewpoints, baselines, splits, cameras), :mod:`.transaction`
(temporary folder, complete-marker, lock, resume), :mod:`.reading` (:class:`StereoDataset`, :func:`load`),
:mod:`.pictures` (``epipolar.png``). Every public name of those is importable from here too.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
import zipfile
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
from cameras import LinearCamera
from cameras.atomic import mkdir_mode
from cameras.camfile import write_text_atomic
from cameras.epipolar import algebraic_residuals, essential_matrix, fundamental_matrix, sampson_residuals

from ...errors import RendererError
from ...pipeline.executor import check_gpus, run_tasks
from ...pipeline.imageio import write_exr, write_flo, write_pfm, write_png
from ...pipeline.progress import Progress
from ...pipeline.render import film_channels
from ...pipeline.scene import resolve_scene
from ...plugins import set_camera
from ...plugins.variants import set_variant
from .freespace import cameras_in_free_space
from .pictures import epipolar_picture
from .plan import (
    _SAME_SETTINGS,
    DEFAULT_BASELINE,
    DEFAULT_SCENES,
    SPLITS,
    VIEWPOINTS,
    StereoSettings,
    _apportion,
    _kind_pairs,
    _viewpoint,
    check_scenes,
    pair_cameras,
    pair_plan,
    scene_split,
)
from .reading import Dataset, Pair, StereoDataset, _is_pair_folder, _pair_camera, _read_pair_exr, _read_pair_pfm, load
from .rectified import MATCH_GRID, match_score, matched_columns, middlebury_mask, write_rectified
from .resampled import (
    OVERSAMPLE,
    ResampledView,
    fitted_to_scene,
    is_resampled,
    render_resampled,
    resampled_ground_truth,
    shrunk_draw,
    source_size,
    write_resampled,
)
from .transaction import (
    COMPLETE_NAME,
    ENTRY_KEYS,
    FORMAT,
    FORMAT_VERSION,
    LOCK_NAME,
    PAIR_FILES,
    PAIR_ID,
    DatasetLock,
    _entry,
    _finalize_pair,
    _pair_tmpdir,
    _remove_leftovers,
    _resume,
    pair_state,
)
from .truth import STATUS, VISIBLE, dense_ground_truth, opencv_calibration, ray_field

__all__ = ["FORMAT", "FORMAT_VERSION", "DEFAULT_SCENES", "generate", "generate_pair", "pair_plan", "load",
           "Dataset", "Pair", "pair_cameras", "ground_truth_matches", "pair_state", "DatasetLock", "LOCK_NAME",
           "COMPLETE_NAME", "PAIR_FILES", "StereoSettings", "StereoDataset", "epipolar_picture", "scene_split",
           "dataset_readme", "SPLITS", "VIEWPOINTS", "DEFAULT_BASELINE", "ENTRY_KEYS", "PAIR_ID", "MIXED_SLIT_RATIOS"]
# the private helpers stay importable from here as before the split (tests and scripts reach some of them)
_MOVED = (_SAME_SETTINGS, _apportion, _kind_pairs, _viewpoint, _is_pair_folder, _pair_camera, _read_pair_exr,
          _read_pair_pfm, _entry, _finalize_pair, _pair_tmpdir, _remove_leftovers, _resume)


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


def _mono8(mask: np.ndarray) -> np.ndarray:
    return np.asarray(mask, dtype=np.uint8)[:, :, None]


def _film_camera(cam: LinearCamera, size: tuple[int, int]) -> LinearCamera:
    """``cam``'s map on a retina of ``size`` pixels (the scene is loaded with the film size its renders have)."""
    W, H = size
    return LinearCamera(cam.map, cam.retina_origin, cam.ex * cam.width / W, cam.ey * cam.height / H, W, H)


#: A mixed rectified pair with a two-slit camera that no draw makes usable by a matcher is planned again with its
#: slits this much nearer (ratios of their distances behind the retina; ``cameras.look_at``'s default is 2.5).
MIXED_SLIT_RATIOS = (1.75, 1.3)


def _matched(sc: Any, cams: tuple) -> tuple:
    """A mixed rectified pair with view 1's columns matched to view 0's in the loaded scene."""
    return matched_columns(cams, sc, MATCH_GRID)


def _match_score(sc: Any, cams: tuple) -> float:
    """How far a mixed rectified pair is from one a matcher can use (at most 1 passes)."""
    return match_score(cams, sc, MATCH_GRID)


def _matched_plan(plan: Any, adjust: Any, rng: np.random.Generator) -> tuple:
    """``adjust(plan(rng))``: a redraw of a mixed rectified pair, its columns matched."""
    return adjust(plan(rng))


def generate_pair(out: str | os.PathLike, i: int, settings: StereoSettings | Mapping[str, Any]) -> dict[str, Any]:
    """Render pair ``i`` of a dataset into a temporary folder and rename it into place (one task).

    Everything random comes from ``default_rng([seed, i])``, so the result does not depend on which
    process or machine runs it. The scene is loaded once; the sensor moves from view to view. The renders
    are RGB only: the ground truth is cast exactly at pixel centres (:func:`dense_ground_truth`). Returns the
    manifest entry (with ``matches`` and ``seconds``); a pair folder that already exists is left alone
    (``skipped``). ``settings`` may be a mapping of :class:`StereoSettings`' fields.
    """
    settings = StereoSettings.of(settings)
    if mi.variant() is None:
        set_variant(settings.worker_variant)
    outp = Path(out)
    entry = pair_plan(settings, i)
    pid, scene, (k0, k1), seed = entry["id"], entry["scene"], entry["kinds"], settings.seed
    final = outp / pid
    if final.is_dir():
        return dict(entry, skipped=True)
    width, height, spp, stride = settings.width, settings.height, settings.spp, settings.stride
    t0 = time.perf_counter()
    rng = np.random.default_rng([seed, i])
    rectified = settings.rectified
    source = resolve_scene(scene)  # the pair's scene, resolved once: its cameras and its load
    plan = plan_base = partial(pair_cameras, source, (k0, k1), width, height, baseline=settings.baseline,
                               baseline_in=settings.baseline_in, viewpoints=settings.viewpoints,
                               rectified=rectified, with_rectification=rectified)
    cams = plan(rng)
    cam0, cam1, T = cams[:3]
    tmp = _pair_tmpdir(outp, pid)
    try:
        rgbs, truth = [], []
        resampled = is_resampled(cams)
        # one scene for the pair: the sensor moves from view to view (no second load, the kernel is reused)
        sc = source.load(cam0, spp=spp)[0]
        adjust = score = rebuild = None
        if resampled:  # the plane and the disparities fitted to the scene's depths
            adjust = partial(fitted_to_scene, sc)
            plan = partial(_matched_plan, plan, adjust)
            rebuild = shrunk_draw
            cams = adjust(cams)
        elif rectified and k0 != k1:  # a mixed pair: view 1's columns matched to view 0's where the scene is, and
            adjust = partial(_matched, sc)  # a pair a matcher can use (row scale and disparity span) sought
            score = partial(_match_score, sc)
            plan = partial(_matched_plan, plan, adjust)
            cams = adjust(cams)
        # both views' rays must start in free space: else seeded redraws, then smaller retinas (freespace.py)
        cams, entry["free_space"] = cameras_in_free_space(
            sc, cams, lambda k: plan(np.random.default_rng([seed, i, 7, k])), reference=source.viewpoint().eye,
            adjust=adjust, rebuild=rebuild, extra_score=score)
        if score is not None and "two-slit" in (k0, k1) and not entry["free_space"]["extra_passed"]:
            # no draw a matcher can use: the two-slit camera's slits brought nearer each other (its row scale
            # changes with depth Z as Z / (Z - step), step = the distance between the slits)
            for attempt, ratio in enumerate(MIXED_SLIT_RATIOS, start=1):
                again = partial(_matched_plan, partial(plan_base, slit_ratio=ratio), adjust)
                found = cameras_in_free_space(
                    sc, again(np.random.default_rng([seed, i, 11, attempt])),
                    lambda k, again=again, attempt=attempt: again(np.random.default_rng([seed, i, 7, k, attempt])),
                    reference=source.viewpoint().eye, adjust=adjust, extra_score=score)
                if found[1]["extra_passed"]:
                    cams, entry["free_space"] = found
                    entry["free_space"]["slit_ratio"] = ratio
                    break
        cam0, cam1, T = cams[:3]
        if resampled:  # the views are rendered on finer source retinas of one film size: the scene loaded again
            del sc
            sc = source.load(_film_camera(cam0, source_size(cams[3])), spp=spp)[0]
        for view, (cam, other) in enumerate(((cam0, cam1), (cam1, cam0))):
            render_seed = int(rng.integers(0, 2**31 - 1))
            header = {"camera": json.dumps(cam.to_dict()),
                      "settings": json.dumps({"spp": spp, "seed": render_seed, "scene": scene})}
            if resampled:  # the image is not this camera's: it is resampled at the rectified pixels
                rgb = render_resampled(sc, cams[3], view, spp, render_seed)
                header["resampled"] = json.dumps({"source": f"cam{view}.json", "map": f"resample.npz source{view}",
                                                  "oversample": OVERSAMPLE})
            else:
                set_camera(sc.sensors()[0], cam)
                mi.render(sc, spp=spp, seed=render_seed)
                rgb = film_channels(sc.sensors()[0].film())["rgb"]
            rgbs.append(rgb)
            write_exr(tmp / f"im{view}.exr", {"rgb": rgb}, header)
            write_png(tmp / f"im{view}.png", rgb)
            cameras.save_camera(cam, tmp / f"cam{view}.json")
            gt = resampled_ground_truth(sc, cams[3], view) if resampled else dense_ground_truth(sc, cam, other)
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
            if settings.rays:
                rf = ray_field(ResampledView(cams[3], view) if resampled else cam)
                np.savez_compressed(tmp / f"rays{view}.npz", **rf)
            if settings.flow:  # the correspondences as optical flow, for pairs no row-searching matcher can use
                centres = np.stack(np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5), axis=2)
                write_flo(tmp / f"flow{view}.flo", gt["corr"] - centres)
        del sc  # free the scene before the next pair loads its own (see docs/kernel-reuse.md)
        views = (ResampledView(cams[3], 0), ResampledView(cams[3], 1)) if resampled else (cam0, cam1)
        m = ground_truth_matches(None, views[0], views[1], stride, truth=truth[0])
        rev = ground_truth_matches(None, views[1], views[0], stride, truth=truth[1])
        for view in (0, 1):  # one grey channel, 0 / 128 / 255 (invalid / occluded / visible) as MiddEval3
            write_png(tmp / f"mask{view}nocc.png", _mono8(middlebury_mask(truth[view]["status"])), linear=False)
        extra = {}
        if resampled:  # the matches' pixels of the cameras themselves (cam{v}.json), for F and E
            extra = {"cam_px0": cam0.project(m["points"]), "cam_px1": cam1.project(m["points"])}
        savez(tmp / "matches.npz", px0=m["px0"], px1=m["px1"], points=m["points"], view1_px1=rev["px0"],
              view1_px0=rev["px1"], view1_points=rev["points"], **extra)
        if resampled:  # disp0/disp1, calib.txt, rectification.json, resample.npz
            entry["rectification"] = write_resampled(tmp, cams[3], cams[4], truth)
        elif rectified:  # disp0/disp1, the masks again (epipoles), calib.txt, rows.npz, rectification.json
            b = float(-T[:3, 3] @ cams[3].e_s)  # signed along the rows: view 0's in-plane centres + b e_s = view 1's
            entry["rectification"] = write_rectified(tmp, cams[3], truth, b, cam0.type == "pinhole")
        ep = _epipolar_json(cam0, cam1, T, {"px0": extra["cam_px0"], "px1": extra["cam_px1"]} if resampled else m)
        write_text_atomic(tmp / "epipolar.json", json.dumps(ep, indent=1) + "\n")
        if len(m["px0"]):
            pick = np.random.default_rng([seed, i, 1]).choice(len(m["px0"]), min(6, len(m["px0"])), replace=False)
            pic = epipolar_picture(rgbs[0], rgbs[1], cam0, cam1, m["px0"][pick], m["px1"][pick],
                                   rows=resampled)
            write_png(tmp / "epipolar.png", pic, linear=False)
        if not _finalize_pair(tmp, final, dict(entry, matches=int(len(m["px0"]))), settings):
            return dict(entry, skipped=True)  # another worker finished the same pair meanwhile (a retried task)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    res = ep.get("residuals", {})
    return dict(entry, matches=int(len(m["px0"])), seconds=round(time.perf_counter() - t0, 3),
                F_residual=res.get("F_algebraic_max"))


def dataset_readme(settings: StereoSettings | Mapping[str, Any]) -> str:
    """The ``README.md`` written into every dataset: files, codes and conventions (format version 5)."""
    settings = StereoSettings.of(settings)
    codes = "\n".join(f"| {k} | {v} |" for k, v in STATUS.items())
    rect = ("\n- `disp0.pfm`, `disp1.pfm`: disparities of both views, `x0 - x1` in pixels (MiddEval3: `x_left = "
            "x_right + d`) at every hit pixel (`inf` where none), rows shared: `corr0.x = x - disp0`, "
            "`corr1.x = x + disp1`. `calib.txt`: Middlebury 2014 calibration (pinholes: `Z = baseline * f / "
            "(d + doffs)`; other families: no `cam0`/`cam1`, `f` per row in `rows.npz`). `rows.npz`: the per-row "
            "model (`f`, `s0`, `pixel_size`, `shift`, `baseline`, `doffs`, ...); depth along the ray: "
            "`tau = f B / (d + doffs) - f h`, `g = (x h - s0) / (f h)` (view 1: `((x + shift) h - s0 - B) / (f h)`), "
            "`depth = tau sqrt(1 + g^2)`. Mixed pairs (two kinds, `mixed` in `rows.npz`; no `f`, `doffs` in "
            "calib.txt): `a0 = x h`, `a1 = (scale1 (x - d) + shift) h` (view 1's pixels `scale1` times as wide, "
            "its columns matched to view 0's), `g_v = (a_v w_v - s_v) / (-t_v)` with "
            "`Q_v = (s_v, t_v, w_v)` (`rows.npz` `Q0`, `Q1`), `tau = (a0 - a1) / (g1 - g0)`; the masks are 0 "
            "within 2 px of each row's epipole. `rectification.json`: family, case, shared line; the rectified "
            "views are linear cameras (`linear: true`, `resampled: false`).\n- Oblique pairs (`resampled: true` in "
            "`rectification.json`, family `quadrics`): no linear camera is a rectified view, so each image is "
            "camera `cam{v}.json` rendered 2x finer and resampled bilinearly at the rectified pixels (`resample.npz` "
            "`source{v}`: the camera's pixel each rectified pixel centre shows); the ground truth, masks, disparities "
            "and `matches.npz` `px0`/`px1` are in rectified pixels (`cam_px0`/`cam_px1`: the cameras' pixels, those "
            "of `epipolar.json`); no `rows.npz`; depth from disparity by `QuadricRectification.from_dict("
            "rectification.json quadrics, cam0, cam1).depth_from_disparity(pixels, disp0)` (Python: "
            "`pair.quadric_rectification`)."
            if settings.rectified else "")
    rays = ("\n- `rays0.npz`, `rays1.npz`: `origins`, `directions` (H, W, 3), each view's rays at pixel centres."
            if settings.rays else "")
    rays += ("\n- `flow0.flo`, `flow1.flo`: `corr - pixel centre` of each view as optical flow (Middlebury `.flo`: "
             "float32 202021.25, int32 width, height, then rows of u, v; 1e10 where not visible in both)."
             if settings.flow else "")
    return f"""# lincam stereo dataset (format version {FORMAT_VERSION})

Made by lincam {cameras.__version__}; settings in `dataset.json` (`settings`), one entry per pair in
`pairs` (scene, kinds, seed{', split' if settings.split else ''}). A `pair_NNNN/` folder is renamed into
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
    of the stereo-compatible families (pinhole, two-slit, pushbroom, pencil same-kind and mixed pairs, rendered
    with linear cameras; oblique pairs, resampled) in Middlebury's layout (``disp0.pfm``, ``disp1.pfm``,
    ``calib.txt``, ``rows.npz`` or ``resample.npz``); ``rays`` writes each view's ray field;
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
    if executor not in (None, "ray"):
        raise RendererError(f"`executor`: expected 'ray' (or none for this process), got {executor!r}")
    settings = StereoSettings(pairs=pairs, kinds=kinds, scenes=scene_names, width=width, height=height, spp=spp,
                              seed=seed, stride=stride, rectified=rectified, rays=rays, flow=flow, baseline=baseline,
                              baseline_in=baseline_in, viewpoints=viewpoints, kind_pairs=kind_pairs,
                              kind_sampling=kind_sampling, split=split, split_by=split_by,
                              explicit_kinds=kinds is not None)
    if executor == "ray":
        check_gpus(gpus_per_task, address, "`gpus_per_task`")
    v = set_variant(variant) if executor is None else (variant or "per-worker")
    settings = settings.with_variant(v, variant)  # recorded: the variant set; workers set the one asked for
    check_scenes(settings)
    outp = Path(out)
    new_folder = not outp.exists()
    mkdir_mode(outp)
    fresh = False  # a dataset this call started: undone if it fails before its first pair
    try:
        with DatasetLock(outp, command or "renderer.products.stereo.generate"):
            fresh = not (outp / "dataset.json").exists() and not any(_is_pair_folder(p) for p in outp.iterdir())
            done, t_start = _generate_locked(outp, settings, pairs, executor, address, workers, gpus_per_task,
                                             command, stream)
    except BaseException:
        if fresh and not any(_is_pair_folder(p) for p in outp.iterdir()):
            for name in ("dataset.json", "README.md", LOCK_NAME):
                (outp / name).unlink(missing_ok=True)
            if new_folder:
                try:
                    outp.rmdir()  # only when nothing else is in it
                except OSError:
                    pass
        raise
    total = time.perf_counter() - t_start
    if done:
        print(f"{done} pairs in {total:.1f} s ({60 * done / total:.1f} pairs/min)", file=stream)
    return load(outp)


def _generate_locked(outp: Path, settings: StereoSettings, pairs: int, executor: str | None, address: str | None,
                     workers: int | None, gpus_per_task: float, command: str | None, stream: Any
                     ) -> tuple[int, float]:
    """:func:`generate`'s work under the dataset lock: resume, then make the missing pairs; returns the pairs
    made and the start time."""
    _remove_leftovers(outp)
    entries = _resume(outp, settings, stream)
    manifest = {"format": FORMAT, "version": FORMAT_VERSION,
                "generator": command or "renderer.products.stereo.generate",
                "lincam_version": cameras.__version__, "settings": settings.to_dict(), "pairs": []}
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

    bar = Progress(pairs, "pairs", records=False, initial=len(entries))  # counted as the skipped lines are
    if executor == "ray":
        results = run_tasks(generate_pair, ((str(outp), i, settings) for i in todo), address=address,
                            workers=workers, gpus_per_task=gpus_per_task, stream=stream)
    else:
        results = (generate_pair(outp, i, settings) for i in todo)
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
    return done, t_start

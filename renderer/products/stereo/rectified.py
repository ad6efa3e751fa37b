"""Rectified stereo pairs beyond pinholes: which kind pairs, their cameras, disparities, masks and calibration.

The geometry is :mod:`cameras.epipolar.stereo` (``stereo_partner``, ``rectify``, ``RectifiedPair``); this module
turns it into the Middlebury layout of a dataset pair: ``disp0.pfm``, ``disp1.pfm``, ``mask0nocc.png``,
``mask1nocc.png`` (0 / 128 / 255), ``calib.txt``, ``rows.npz`` (the per-row model) and ``rectification.json``.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from cameras import LinearCamera
from cameras.camfile import write_text_atomic
from cameras.epipolar import RectifiedPair, rectify, stereo_partner
from cameras.errors import CameraError

from ...errors import RendererError
from ...pipeline.imageio import write_pfm, write_png
from .casting import grid_hits
from .truth import NO_HIT, OCCLUDED, OUTSIDE, VISIBLE, middlebury_calib, middlebury_range

__all__ = ["RECTIFIED_KINDS", "RESAMPLED_KINDS", "MIXED_REFUSED", "check_rectified_kind_pairs", "rectified_cameras",
           "pinhole_rectification", "rectification_of", "disparities", "middlebury_mask", "row_formula",
           "depth_from_rows", "rectified_calib", "write_rectified", "row_scale", "matched_columns", "MATCH_GRID",
           "match_score", "MAX_ROW_SCALE", "MAX_DISPARITY_SPAN",
           "EPIPOLE_MARGIN", "MASK_INVALID", "MASK_OCCLUDED", "MASK_VISIBLE"]

#: Kinds whose same-kind pairs ``--rectified`` makes by resampling (their rectified views are not linear cameras).
RESAMPLED_KINDS = ("oblique",)
#: Kinds whose pairs ``--rectified`` makes (same-kind and mixed): view 1 is ``stereo_partner(view 0, baseline)`` (or a
#: camera of the other kind moved to share a line with view 0) and both are rectified with linear cameras (no
#: resampling).
RECTIFIED_KINDS = ("pinhole", "two-slit", "pushbroom", "pencil")
#: Mixed kind pairs ``--rectified`` refuses (:func:`check_rectified_kind_pairs`): a pushbroom with another kind.
MIXED_REFUSED = tuple((a, b) for a in RECTIFIED_KINDS for b in RECTIFIED_KINDS
                      if a != b and "pushbroom" in (a, b))
#: MiddEval3's ``mask0nocc.png`` values: invalid (no ground truth), occluded, visible (non-occluded).
MASK_INVALID, MASK_OCCLUDED, MASK_VISIBLE = 0, 128, 255
#: Pixels this close (rectified pixels) to an in-row epipole are invalid in the masks: depth is undetermined there.
EPIPOLE_MARGIN = 2.0

_WHY_NOT = {
    "orthographic": "a translated orthographic camera has the same rays (no parallax), and with a pinhole it is "
                    "not rectifiable this way",
}


def check_rectified_kind_pairs(pairs: list[tuple[str, str]]) -> None:
    """Refuse, before any work, a kind pair that ``--rectified`` cannot make, with the reason.

    Rectified pairs are pairs of two of :data:`RECTIFIED_KINDS`: same-kind pairs (view 1 = view 0 moved along the
    line its rays share: the baseline, a slit, the axis, or across a pushbroom's path) and mixed pairs (view 1 of
    the other kind placed like view 0, then moved so that the two share a line: the pinhole's centre on the other's
    slit, path or axis, or a slit, path or axis of each made to coincide; ``stereo_partner(..., partner=)``).

    A pushbroom pairs only with a pushbroom (:data:`MIXED_REFUSED`): inside every epipolar plane its rays are
    parallel while a pinhole's, two-slit's or pencil's meet in a point, so view 1's image along a row is scaled
    against view 0's in proportion to the depth; no retina makes that scale one over a scene, and a block matcher
    fails on such pairs (``benchmarks/bench_rectified.py``: SGBM bad-2 about 2 to 3 times the pinhole pairs' with
    the columns matched at the scene's median depth, docs/stereo-format.md).

    Raises
    ------
    RendererError
        A kind without a rectified partner (orthographic), an oblique camera with one of another kind, or a
        pushbroom with a camera of another kind. Oblique/oblique pairs pass: their epipolar surfaces are doubly
        ruled quadrics, and they are rectified by resampling (:mod:`~renderer.products.stereo.resampled`).
    """
    for pair in pairs:
        if pair[0] == pair[1] and pair[0] in RESAMPLED_KINDS:
            continue  # resampled through a plane (renderer.products.stereo.resampled)
        if pair[0] != pair[1] and any(k in RESAMPLED_KINDS for k in pair):
            raise RendererError(f"`rectified`: the kind pair {'/'.join(pair)} cannot be rectified: an oblique camera "
                                "has no line that meets all its rays, so its only rectified partners are oblique "
                                "cameras sharing its epipolar quadrics (oblique/oblique pairs are made, resampled); "
                                f"rectified kinds: {', '.join(RECTIFIED_KINDS + RESAMPLED_KINDS)} (oblique with "
                                "oblique only, a pushbroom with a pushbroom only)")
        for a in pair:
            if a not in RECTIFIED_KINDS:
                raise RendererError(f"`rectified`: the kind pair {'/'.join(pair)} cannot be rectified with linear "
                                    f"cameras: {_WHY_NOT.get(a, a)}; rectified kinds: "
                                    f"{', '.join(RECTIFIED_KINDS)} (any pair of them, but a pushbroom pairs "
                                    "with a pushbroom only), and oblique/oblique (resampled)")
        if pair[0] != pair[1] and "pushbroom" in pair:
            other = pair[1] if pair[0] == "pushbroom" else pair[0]
            raise RendererError(f"`rectified`: the kind pair {'/'.join(pair)} is not made: in each epipolar plane "
                                f"the pushbroom's rays are parallel and the {other} camera's meet in a point, so "
                                "view 1's image along a row is scaled against view 0's in proportion to the depth "
                                "(no retina makes it one over a scene; a stereo matcher fails on it); a pushbroom "
                                "pairs with a pushbroom only (mixed rectified pairs: any two of pinhole, two-slit, "
                                "pencil)")


def _translation(cam0: LinearCamera, cam1: LinearCamera) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = cam1.retina_origin - cam0.retina_origin
    return T


def rectification_of(cam0: LinearCamera, cam1: LinearCamera) -> RectifiedPair:
    """The :class:`RectifiedPair` of an already rectified pair (both retinas in one plane, rows on the epipolar
    planes, e.g. a pinhole view 1 = view 0 translated along its rows, or the retinas of a ``rectify`` result scaled
    about their centres), holding exactly these two cameras (``rectify`` would rebuild them to 1e-12).

    A view 1 whose pixels are not as wide as view 0's along the rows (``RectifiedPair.with_columns``: mixed pairs
    with matched columns) is checked directly: the shared line, plane, ``ey`` and row direction are ``rectify``'s,
    view 0 is ``rectify``'s view 0 (placement and size aside), and view 1's retina lies on the same rows
    (``o1 - o0`` along ``ex``, ``ey1 = ey0``, ``ex1`` along ``ex0``), each to 1e-9.

    Raises
    ------
    RendererError
        ``rectify`` does not give back these cameras to 1e-9 (the pair is not rectified).
    """
    k = float(np.linalg.norm(cam1.ex) / np.linalg.norm(cam0.ex))
    if abs(k - 1.0) > 1e-12:
        return _rectification_with_columns(cam0, cam1, k)
    rp = rectify(cam0, cam1)
    h = float(np.linalg.norm(cam0.ex))
    shift = float((cam1.retina_origin - cam0.retina_origin) @ (cam0.ex / h) / h)
    for v, (a, b) in enumerate(((rp.cam0, cam0), (rp.cam1, cam1))):
        gap = max(np.abs(a.retina_origin - b.retina_origin).max(), np.abs(a.ex - b.ex).max(),
                  np.abs(a.ey - b.ey).max())
        if gap > 1e-9 * max(1.0, float(np.abs(b.retina_origin).max())) or (a.width, a.height) != (b.width, b.height):
            raise RendererError(f"view {v}: the {cam0.type} pair is not rectified (its rectification moves the retina "
                                f"by {gap:.3g})")
    return dataclasses.replace(rp, cam0=cam0, cam1=cam1, pixel_size=h, shift=shift)


def _rectification_with_columns(cam0: LinearCamera, cam1: LinearCamera, k: float) -> RectifiedPair:
    """:func:`rectification_of` for a view 1 whose pixels are ``k`` times as wide as view 0's along the rows."""
    try:
        rp = rectify(cam0, cam1)  # the line, plane and row frame (its retinas are placed anew: not compared)
    except CameraError as e:
        raise RendererError(f"the {cam0.type}/{cam1.type} pair is not rectified: {e}") from None
    h = float(np.linalg.norm(cam0.ex))
    u, v = rp.e_s, rp.cam0.ey / np.linalg.norm(rp.cam0.ey)
    L = max(1.0, float(np.abs(cam0.retina_origin).max()))
    gaps = {"view 0's rows": np.abs(cam0.ex / h - u).max(),
            "view 0's columns": np.abs(cam0.ey / np.linalg.norm(cam0.ey) - v).max(),
            "view 0's plane": abs((cam0.retina_origin - rp.cam0.retina_origin) @ rp.normal) / L,
            "view 1's rows": np.abs(cam1.ex / (k * h) - u).max(),
            "view 1's columns": np.abs(cam1.ey - cam0.ey).max() / h,
            "view 1's row origin": np.abs((cam1.retina_origin - cam0.retina_origin)
                                          - ((cam1.retina_origin - cam0.retina_origin) @ u) * u).max() / L}
    bad = {nm: g for nm, g in gaps.items() if not g <= 1e-9}
    if bad:
        nm, g = next(iter(bad.items()))
        raise RendererError(f"the {cam0.type}/{cam1.type} pair is not rectified ({nm} off by {g:.3g})")
    shift = float((cam1.retina_origin - cam0.retina_origin) @ u / h)
    return dataclasses.replace(rp, cam0=cam0, cam1=cam1, pixel_size=h, shift=shift, scale1=k)


#: The name :mod:`~renderer.products.stereo.dataset` uses for pinhole pairs (the function is not pinhole-specific).
pinhole_rectification = rectification_of


def rectified_cameras(cam0: LinearCamera, baseline: float, partner: LinearCamera | None = None
                      ) -> tuple[RectifiedPair, np.ndarray]:
    """The rectified pair of view 0 and its ``stereo_partner`` moved by ``baseline``, and the motion.

    Same-kind pairs (``partner`` None, view 0 not a pinhole): view 1 is view 0 moved along its shared line, and the
    rectified images have view 0's size (a pushbroom's turned by 90 degrees). Mixed pairs (``partner``, a camera of
    another kind placed like view 0): view 1 is ``partner`` moved so that the two share a line, then by
    ``baseline`` along it; the rectified images are fitted into view 0's width x height.

    Returns ``(rp, Wm)``: ``rp.cam0``, ``rp.cam1`` are the linear cameras to render (the original maps on new
    retinas, no resampling) and ``Wm`` the world translation from view 1 as placed (view 0, or ``partner``) to view 1.

    Raises
    ------
    RendererError
        ``stereo_partner`` or ``rectify`` found no pair or no linear rectified view for this viewpoint (the message
        says why).
    """
    try:
        if partner is None:
            cam1 = stereo_partner(cam0, float(baseline))
            return rectify(cam0, cam1), _translation(cam0, cam1)
        cam1 = stereo_partner(cam0, float(baseline), partner=partner)
        rp = rectify(cam0, cam1, width=cam0.width, height=cam0.height)
    except CameraError as e:
        kinds = cam0.type if partner is None else f"{cam0.type}/{partner.type}"
        raise RendererError(f"`rectified`: a {kinds} pair cannot be rectified here: {e}") from None
    return rp, _translation(partner, cam1)


#: Rays of view 0 cast to find where the scene is before view 1's columns are matched (:func:`matched_columns`).
MATCH_GRID = (96, 72)


def matched_columns(draw: tuple, scene_obj: Any, grid: tuple[int, int] = MATCH_GRID) -> tuple:
    """A planned rectified pair ``(cam0, cam1, T, rp)`` with view 1's columns matched to view 0's in the loaded
    scene ``scene_obj`` (``RectifiedPair.matched_columns`` on the points a ``grid`` of view 0's rays meets): view 1's
    image along a row as wide as view 0's at the median of the scene's row scale, the smallest disparity 2 px. View
    0, the rays of view 1 and ``T`` are unchanged; view 1's retina moves along the rows and its pixels widen or
    narrow along them (an affine change of its columns; the rows stay exact).

    Raises
    ------
    RendererError
        View 0 sees nothing of the scene, or a point is behind a view.
    """

    rp = draw[3]
    X = grid_hits(scene_obj, rp.cam0, grid)
    hit = np.all(np.isfinite(X), axis=2)
    try:
        m = rp.matched_columns(X[hit])
    except CameraError as e:
        raise RendererError(f"`rectified`: view 1's columns of the {rp.cam0.type}/{rp.cam1.type} pair cannot be "
                            f"matched to view 0's: {e}") from None
    return (m.cam0, m.cam1, draw[2], m) + tuple(draw[4:])


#: A mixed pair is one a matcher can use (:func:`match_score`) when view 1's row scale against view 0's stays within
#: ``[1 / MAX_ROW_SCALE, MAX_ROW_SCALE]`` over 90 % of what view 0 sees (5th to 95th percentile) ...
MAX_ROW_SCALE = 1.25
#: ... and its disparities span at most this fraction of the image width (pinhole pairs: up to about a third).
MAX_DISPARITY_SPAN = 0.5


def match_score(draw: tuple, scene_obj: Any, grid: tuple[int, int] = MATCH_GRID) -> float:
    """How far a planned mixed rectified pair ``(cam0, cam1, T, rp)`` is from one a block matcher can use, as a
    score (at most 1 passes): the larger of ``max(p95, 1 / p5) / MAX_ROW_SCALE`` with ``p5``, ``p95`` the
    percentiles of view 1's row scale against view 0's (``RectifiedPair.column_scale``) and of the disparity span
    (largest minus smallest) over ``MAX_DISPARITY_SPAN`` times the width, both on the points a ``grid`` of view 0's
    rays meets. A two-slit camera's in-plane centre is a forward step from the other view's, so the row scale changes
    with depth (``Z / (Z - step)``): near surfaces (a room's walls seen from close) spread it, and a smaller field of
    view or another viewpoint brings it back (:func:`~.freespace.cameras_in_free_space` with ``extra_score``)."""

    rp = draw[3]
    X = grid_hits(scene_obj, rp.cam0, grid)
    X = X[np.all(np.isfinite(X), axis=2)]
    if len(X) < 2:
        return float("inf")
    cs = rp.column_scale(*rp.in_plane_depth(X))
    cs = cs[np.isfinite(cs) & (cs > 0)]
    if not len(cs):
        return float("inf")
    p5, p95 = np.percentile(cs, [5, 95])
    d = rp.cam0.project(X)[:, 0] - rp.cam1.project(X)[:, 0]
    span = float(np.ptp(d[np.isfinite(d)])) if np.isfinite(d).any() else float("inf")
    return float(max(max(p95, 1.0 / p5) / MAX_ROW_SCALE, span / (MAX_DISPARITY_SPAN * rp.width)))


def disparities(rp: RectifiedPair, points0: np.ndarray, points1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``disp0``, ``disp1`` (H, W) float64, MiddEval3's sign (``x_left = x_right + d``), ``inf`` where no hit.

    ``disp0 = x0 - corr0.x`` at view 0's pixel centres ``x0`` with ``corr0 = cam1.project(X)`` of the hit point
    ``X`` (occluded pixels keep their geometric disparity); ``disp1 = corr1.x - x1`` at view 1's pixel centres.
    """
    out = []
    for v, (pts, other) in enumerate(((points0, rp.cam1), (points1, rp.cam0))):
        h, w = pts.shape[:2]
        d = np.full((h, w), np.inf)
        hit = np.all(np.isfinite(pts), axis=2)
        x = np.broadcast_to(np.arange(w) + 0.5, (h, w))[hit]
        px = other.project(pts[hit])[:, 0]
        d[hit] = x - px if v == 0 else px - x
        out.append(d)
    return out[0], out[1]


def middlebury_mask(status: np.ndarray, near_epipole: np.ndarray | None = None) -> np.ndarray:
    """MiddEval3 mask from the status codes: 255 visible in both, 128 occluded or outside the other view (its
    disparity is known, its match is not), 0 no hit; pixels ``near_epipole`` are 0 (depth undetermined)."""
    m = np.full(status.shape, MASK_INVALID, dtype=np.uint8)
    m[status == VISIBLE] = MASK_VISIBLE
    m[(status == OCCLUDED) | (status == OUTSIDE)] = MASK_OCCLUDED
    m[status == NO_HIT] = MASK_INVALID
    if near_epipole is not None:
        m[near_epipole] = MASK_INVALID
    return m


def _near_epipole(rp: RectifiedPair, view: int) -> np.ndarray | None:
    py = np.arange(rp.height) + 0.5
    e = rp.row_epipoles(py)[:, view]
    if not np.any(np.isfinite(e)):
        return None
    x = np.arange(rp.width) + 0.5
    return np.abs(x[None, :] - e[:, None]) < EPIPOLE_MARGIN


def row_formula(rp: RectifiedPair, baseline: float) -> dict[str, np.ndarray]:
    """The per-row Middlebury model of a pair translated along its shared line (``rows.npz``).

    Adds to :meth:`RectifiedPair.row_model` ``f`` (H,) (signed distance in pixels from the row to the line through
    view 0's in-plane centre ``Q0(py)`` parallel to it), ``s0`` (H,) (``Q0``'s position along the row, world
    units from the row origin), ``baseline`` and ``doffs = baseline / h - shift``: with them
    ``tau = f baseline / (d + doffs) - f h``, ``g_v = (a_v - s_v) / (f h)`` (``a0 = px0 h``,
    ``a1 = (px1 + shift) h``, ``s1 = s0 + baseline``) and ``depth_v = tau sqrt(1 + g_v^2)``
    (:func:`depth_from_rows`). For a mixed pair (``mixed``) that per-row form does not hold (view 1's in-plane
    centre ``Q1`` is not ``Q0`` moved along the row); the general one does: ``a0 = px0 h``,
    ``a1 = (scale1 (px0 - d) + shift) h`` (``scale1``: view 1's column scale, ``rows.npz`` ``scale1``),
    ``g_v = (a_v w_v - s_v) / (-t_v)`` with ``Q_v = (s_v, t_v, w_v)``, ``tau = (a0 - a1) / (g1 - g0)``.
    """
    rows = rp.row_model()
    h = rp.pixel_size
    Q0 = rows["Q0"]
    with np.errstate(divide="ignore", invalid="ignore"):
        rows["f"] = -Q0[:, 1] / (Q0[:, 2] * h)
        rows["s0"] = Q0[:, 0] / Q0[:, 2]
    rows["baseline"] = np.float64(baseline)
    rows["doffs"] = np.float64(baseline / h - rp.shift)
    # a mixed pair (two kinds): Q1 is not Q0 + baseline e_s, so only the general row formula holds
    rows["mixed"] = np.bool_(rp.cam0.type != rp.cam1.type)
    return rows


def depth_from_rows(rows: dict[str, np.ndarray], pixels: np.ndarray, disparity: np.ndarray,
                    view: int = 0) -> np.ndarray:
    """Distance along view ``view``'s ray from its retina, from ``rows.npz`` alone (no camera), for pixel centres
    ``pixels`` (N, 2) (``py = j + 0.5``) and their disparities (the formula of :func:`row_formula`)."""
    p = np.asarray(pixels, dtype=np.float64)
    j = np.floor(p[:, 1]).astype(int)
    f, s0 = rows["f"][j], rows["s0"][j]
    h, B, doffs, shift = (float(rows[k]) for k in ("pixel_size", "baseline", "doffs", "shift"))
    d = np.asarray(disparity, dtype=np.float64)
    if bool(rows.get("mixed", False)):  # the general row formula (RectifiedPair.depth_from_disparity's)
        k = float(rows.get("scale1", 1.0))  # view 1's column scale (1 before format 5)
        x = p[:, 0]
        a0, a1 = (x * h, (k * (x - d) + shift) * h) if view == 0 else ((x + d) * h, (k * x + shift) * h)
        Q0, Q1 = rows["Q0"][j], rows["Q1"][j]
        g0 = (a0 * Q0[:, 2] - Q0[:, 0]) / -Q0[:, 1]
        g1 = (a1 * Q1[:, 2] - Q1[:, 0]) / -Q1[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = (a0 - a1) / (g1 - g0)
        g = g0 if view == 0 else g1
        return tau * np.sqrt(1.0 + g * g)
    tau = f * B / (d + doffs) - f * h
    if view == 0:
        g = (p[:, 0] * h - s0) / (f * h)
    else:
        g = ((p[:, 0] + shift) * h - (s0 + B)) / (f * h)
    return tau * np.sqrt(1.0 + g * g)


def rectified_calib(rp: RectifiedPair, rows: dict[str, np.ndarray], disp: np.ndarray) -> str:
    """``calib.txt`` of a non-pinhole rectified pair: Middlebury's keys that apply (no ``cam0``/``cam1``: the views
    have no intrinsic matrix) and the per-row model's name; ``f`` is written when it is the same for every row."""
    f = rows["f"]
    const = bool(np.all(np.isfinite(f)) and np.ptp(f) <= 1e-9 * np.abs(f).max())
    kinds = f"{rp.cam0.type}/{rp.cam1.type}"
    if bool(rows.get("mixed", False)):  # no per-row Middlebury form: no f, no doffs
        return (f"model={kinds}, planes through a shared line, mixed kinds: depth by the general row formula "
                f"(rows.npz Q0, Q1; in-row epipoles masked)\nbaseline={float(rows['baseline']):.10g}\n"
                f"pixel_size={rp.pixel_size:.10g}\nshift={rp.shift:.10g}\nscale1={rp.scale1:.10g}\n"
                + middlebury_range(rp.width, rp.height, disp))
    return (f"model={kinds}, planes through a shared line, per-row Z = baseline*f/(d+doffs) (rows.npz)\n"
            f"doffs={_clean(float(rows['doffs']))}\nbaseline={float(rows['baseline']):.10g}\n"
            f"pixel_size={rp.pixel_size:.10g}\n" + (f"f={float(f[0]):.10g}\n" if const else "f=rows.npz\n")
            + middlebury_range(rp.width, rp.height, disp))


def _clean(x: float) -> str:
    return "0" if abs(x) < 1e-9 else f"{x:.10g}"


def write_rectified(folder: Path, rp: RectifiedPair, truth: list[dict[str, np.ndarray]], baseline: float,
                    pinhole: bool) -> dict[str, Any]:
    """Write a rectified pair's Middlebury files into ``folder`` and return its manifest summary.

    Files: ``disp0.pfm``, ``disp1.pfm`` (:func:`disparities`), ``mask0nocc.png``, ``mask1nocc.png``
    (:func:`middlebury_mask`), ``calib.txt`` (pinholes: :func:`~renderer.products.stereo.truth.middlebury_calib`,
    as before; else :func:`rectified_calib`), ``rows.npz`` (:func:`row_formula`) and ``rectification.json`` (the
    family, case, shared line, ``linear: true``, ``resampled: false``, shift, pixel size, baseline, doffs).
    """
    d0, d1 = disparities(rp, truth[0]["points"], truth[1]["points"])
    write_pfm(folder / "disp0.pfm", d0)
    write_pfm(folder / "disp1.pfm", d1)
    for v in (0, 1):
        mask = middlebury_mask(truth[v]["status"], _near_epipole(rp, v))
        write_png(folder / f"mask{v}nocc.png", mask[:, :, None], linear=False)
    rows = row_formula(rp, baseline)
    if pinhole and rp.cam0.type == rp.cam1.type == "pinhole":
        write_text_atomic(folder / "calib.txt", middlebury_calib(rp.cam0, rp.cam1, d0))
    else:
        write_text_atomic(folder / "calib.txt", rectified_calib(rp, rows, d0))
    with open(folder / "rows.npz", "wb") as fh:
        np.savez(fh, **rows)
    info = {k: v for k, v in rp.to_dict().items() if k not in ("cam0", "cam1")}
    info.update(kinds=[rp.cam0.type, rp.cam1.type], baseline=float(baseline), doffs=float(rows["doffs"]),
                epipoles_in_rows=bool(np.any(np.isfinite(rp.row_epipoles(rows["py"])))),
                row_scale=row_scale(rp, truth[0]))
    write_text_atomic(folder / "rectification.json",
                      json.dumps(dict(info, compatibility=rp.compatibility.to_dict()), indent=1) + "\n")
    return {k: info[k] for k in ("family", "case", "linear", "resampled", "shift", "scale1", "doffs", "baseline",
                                 "row_scale")}


def row_scale(rp: RectifiedPair, truth0: dict[str, np.ndarray]) -> dict[str, float] | None:
    """View 1's scale along the rows against view 0's (``RectifiedPair.column_scale``) at view 0's visible pixels:
    ``{"p5", "median", "p95"}`` (1 for translated same-kind pairs; what a block matcher must tolerate), None when
    no pixel is visible in both."""
    vis = truth0["status"] == VISIBLE
    if not vis.any():
        return None
    cs = rp.column_scale(*rp.in_plane_depth(truth0["points"][vis].astype(np.float64)))
    p5, med, p95 = (float(v) for v in np.percentile(cs[np.isfinite(cs)], [5, 50, 95]))
    return {"p5": round(p5, 4), "median": round(med, 4), "p95": round(p95, 4)}

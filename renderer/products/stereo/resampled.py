"""Rectified oblique pairs by resampling: the pair at a viewpoint, its renders, ground truth and Middlebury files.

An oblique pair's epipolar surfaces are doubly ruled quadrics (``cameras.epipolar.stereo_compatible`` says
``family="quadrics"``), which no plane retina turns into rows: no linear camera is a rectified view. Each view is
therefore rendered with lincam's own linear camera on a retina covering what the rectified view needs
(:data:`OVERSAMPLE` times finer) and resampled bilinearly at the rectified pixels
(``cameras.epipolar.QuadricRectification.source_pixels``); the ground truth is cast exactly along every rectified
pixel's ray. The pair is Pajdla's: the left and right Clifford parallels about an axis beside the view (maps
``diag(S, S)`` and ``diag(S, -S)``, ``S`` the quarter turn, or the other twist), the axis ``2 E`` below the retina
centre (so that the rectified rows run along the image's rows) (``E`` the
width of the view's orthographic camera) and stretched so that the rays tilt by a few degrees; view 1's retina is
moved across so that both see the same part of the plane ``Pi`` behind the scene on which the views are resampled.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
from cameras import LinearCamera
from cameras.camfile import write_text_atomic
from cameras.epipolar import QuadricRectification, rectify_quadrics, stereo_compatible
from cameras.errors import CameraError

from ...errors import RendererError
from ...pipeline.imageio import write_pfm
from ...pipeline.render import film_channels
from ...plugins import set_camera
from .casting import _cast, _grid_pixels
from .freespace import shrunk
from .rectified import RESAMPLED_KINDS
from .truth import NO_HIT, OUTSIDE, VISIBLE, mark_visibility, middlebury_range

__all__ = ["RESAMPLED_KINDS", "OVERSAMPLE", "PLANE_BEYOND", "FIT_GRID", "ObliquePlan", "ResampledView",
           "oblique_pair", "oblique_draw", "fitted_to_scene", "pinhole_range", "shrunk_draw", "is_resampled",
           "source_camera", "render_resampled", "resampled_ground_truth", "rows_gap", "write_resampled",
           "source_size"]

#: Each view is rendered on a retina of its own camera this many times finer (per axis) than the camera's pixels,
#: then resampled at the rectified pixels.
OVERSAMPLE = 2
#: The resampling plane lies this factor beyond the 99.5th percentile of view 0's hit distances (behind the scene:
#: disparities ``x0 - x1`` of one sign, as stereo matchers expect).
PLANE_BEYOND = 1.05
#: Rays of view 0 cast to find the scene's depths (columns, rows).
FIT_GRID = (64, 48)

_S = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class ObliquePlan:
    """What an oblique pair is made from: the view (an orthographic camera: position, direction, extent, size),
    the disparity of the nearest points as a fraction of the width, and the scene's depths (near: the 10th
    percentile of view 0's hit distances; ``plane``: the resampling plane's distance). With ``pinhole`` (view 0's
    viewpoint seen by a pinhole camera) and ``baseline`` (world units), :func:`fitted_to_scene` sets
    ``max_disparity`` to the disparity range that the rectified pinhole pair of that baseline has over the scene's
    depths (:func:`pinhole_range`): a baseline gives an oblique pair the range it gives a pinhole pair at the same
    view. (An oblique pair's disparity is linear in depth, a pinhole pair's in ``1 / depth``: with equal
    disparities of the nearest points, the oblique pair's range is 2-5 times wider in the standard scenes.)"""

    ortho: LinearCamera
    max_disparity: float
    near: float
    plane: float
    pinhole: LinearCamera | None = None
    baseline: float = 0.0


def pinhole_range(pinhole: LinearCamera, baseline: float, near: float, far: float) -> float:
    """The disparity range, as a fraction of the width, of the pinhole pair ``pinhole`` and ``pinhole`` moved by
    ``baseline`` along its rows: ``(d(near) - d(far)) / W`` for the points of its central ray at distances ``near``
    and ``far`` from its retina, ``d(X) = x(X) - x(X - baseline * ex / |ex|)`` (its pixels' x, so
    ``f baseline / z`` for ``z`` the depth from the pinhole's centre)."""
    W, H = pinhole.width, pinhole.height
    o, d = pinhole.rays(np.array([[0.5 * W, 0.5 * H]]))
    X = o[0] + np.array([near, far])[:, None] * (d[0] / np.linalg.norm(d[0]))
    shift = baseline * pinhole.ex / np.linalg.norm(pinhole.ex)
    disp = pinhole.project(X)[:, 0] - pinhole.project(X - shift)[:, 0]
    return float((disp[0] - disp[1]) / W)


def oblique_pair(ortho: LinearCamera, plane_depth: float, near_depth: float, max_disparity: float,
                 twist: int = 1) -> tuple[LinearCamera, LinearCamera, dict[str, float]]:
    """Pajdla's oblique pair at the orthographic view ``ortho`` (see the module docstring), and its parameters.

    Parameters
    ----------
    ortho : LinearCamera
        The view: retina centre, viewing direction, extent ``E`` (its width) and image size.
    plane_depth : float
        Distance of the plane both views see alike (zero disparity), world units.
    near_depth : float
        Distance of the nearest points; their disparity is about ``max_disparity`` of the width (the depth range
        is taken as at least a quarter of ``plane_depth``).
    max_disparity : float
        Fraction of the width.
    twist : {1, -1}
        -1 swaps the two maps (view 0 the right Clifford parallel): the disparities change sign, so that the
        rectified images, whose columns run the way disparities are positive, are not mirrored.

    Returns
    -------
    (cam0, cam1, info)
        The two oblique cameras (world) and ``r0`` (the axis' distance from the retina centre), ``k`` (the
        axis' stretch), ``b`` (view 1's retina shift), ``extent`` and ``tilt_deg`` (the rays' tilt).
    """
    W, H = ortho.width, ortho.height
    o, d = ortho.rays(np.array([[0.5 * W, 0.5 * H]]))
    eye, f = o[0], d[0] / np.linalg.norm(d[0])
    up_img = -ortho.ey / np.linalg.norm(ortho.ey)          # image up
    right = np.cross(up_img, f)                            # (right, up, f) right-handed: a rotation
    right /= np.linalg.norm(right)
    up = np.cross(f, right)
    E = float(np.linalg.norm(ortho.ex) * W)
    r0 = 2.0 * E
    # depth step of the twist: the views' rays drift apart by 2 r0 / k per unit depth, so the nearest point's
    # disparity is about max_disparity of the width
    k = 2.0 * r0 * max(plane_depth - near_depth, 0.25 * plane_depth) / (max_disparity * E)
    b = 2.0 * r0 * plane_depth / k                         # view 1 sees the same part of the plane
    J0, J1 = np.zeros((4, 4)), np.zeros((4, 4))
    J0[:2, :2], J0[2:, 2:] = _S, _S
    J1[:2, :2], J1[2:, 2:] = _S, -_S
    if twist == -1:
        J0, J1 = J1, J0
    # local frame: the twist axis is the local z axis, below the view; the retina centre at (r0, 0, 0) faces +z
    # with the image's up along local x (away from the axis), so that the rows (arcs about the axis) run along
    # the image's rows and the rectified images look like the views
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2] = up, -right, f * k       # right-handed: up x (-right) = f; local z stretched by k
    M[:3, 3] = eye - r0 * up

    def view(J: np.ndarray, shift: float) -> LinearCamera:
        ret = cameras.look_at_retina([r0, shift, 0], [r0, shift, 1], [1, 0, 0], E, W, H)
        return cameras.from_map(J, retina=ret, width=W, height=H).transformed(M)

    c0, c1 = view(J0, 0.0), view(J1, -b)
    # the tilt makes the pair diverge or converge: view 1 must see the plane where view 0 does
    oo, dd = c0.rays(np.array([[0.5 * W, 0.5 * H]]))
    if not c1.in_image(c1.project(oo + plane_depth * dd))[0]:
        c1 = view(J1, b)
    return c0, c1, {"r0": r0, "k": k, "b": b, "extent": E, "tilt_deg": float(np.degrees(np.arctan(r0 / k)))}


def oblique_draw(plan: ObliquePlan) -> tuple:
    """The draw ``(cam0, cam1, T, rect, plan)`` of an oblique pair (of the twist whose rectified images are not
    mirrored against view 0's: their columns run along its ``ex``): the cameras, ``T`` (view 1's retina centre
    against view 0's, as a translation: the two cameras are not one camera moved), the
    :class:`~cameras.epipolar.QuadricRectification` on the plane at ``plan.plane``, and the plan.

    Raises
    ------
    RendererError
        No rectification at this viewpoint (the message says why).
    """
    for twist in (1, -1):  # the twist whose rectified columns run along view 0's (positive disparities)
        c0, c1, _ = oblique_pair(plan.ortho, plan.plane, plan.near, plan.max_disparity, twist)
        try:
            rect = rectify_quadrics(c0, c1, depth=float(plan.plane))
        except CameraError as e:  # the library's advice (another `depth`) is not an option here
            reason = str(e).split(": choose another")[0]
            W, H = plan.ortho.width, plan.ortho.height
            raise RendererError(f"`rectified`: the oblique pair at this viewpoint cannot be rectified at {W}x{H} "
                                f"pixels: {reason} (a wider image, `width`, or another viewpoint may be)") from None
        if rect.e_c @ c0.ex > 0:
            break
    T = np.eye(4)
    T[:3, 3] = -(c1.retina_origin - c0.retina_origin)
    return (c0, c1, T, rect, plan)


def is_resampled(draw: tuple) -> bool:
    """Whether a planned pair is rectified by resampling (its fourth item a ``QuadricRectification``)."""
    return len(draw) > 3 and isinstance(draw[3], QuadricRectification)


def fitted_to_scene(scene_obj: Any, draw: tuple, grid: tuple[int, int] = FIT_GRID) -> tuple:
    """The oblique ``draw`` made again for the depths of the loaded scene: view 0's rays of a ``grid`` are cast,
    ``near`` is the 10th percentile of their hit distances and the plane lies :data:`PLANE_BEYOND` times beyond
    the 99.5th (``far``; so that the scene is in front of it); with the plan's ``pinhole``, the disparity range
    is the pinhole pair's over ``near..far`` (:func:`pinhole_range`, clipped to 1-30 % of the width).

    Raises
    ------
    RendererError
        View 0 sees nothing of the scene.
    """
    plan = draw[4]
    o, d = draw[0].rays(_grid_pixels(draw[0], grid))
    valid, t, _, _ = _cast(scene_obj, o, d)
    t = t[valid & np.isfinite(t)]
    if len(t) < 2:
        raise RendererError("`rectified`: view 0 of the oblique pair sees nothing of the scene")
    near, far = (float(v) for v in np.percentile(t, [10, 99.5]))
    md = plan.max_disparity
    if plan.pinhole is not None and far > near > 0:
        md = float(np.clip(pinhole_range(plan.pinhole, plan.baseline, near, far), 0.01, 0.3))
    return oblique_draw(replace(plan, near=near, plane=PLANE_BEYOND * far, max_disparity=md))


def shrunk_draw(draw: tuple, factor: float) -> tuple:
    """The oblique ``draw`` with its view scaled by ``factor`` about its centre (a smaller field of view)."""
    plan = draw[4]
    return oblique_draw(replace(plan, ortho=shrunk(plan.ortho, factor)))


@dataclass(frozen=True)
class ResampledView:
    """View ``view`` of a resampled pair as the camera its images are: ``project`` gives rectified pixel
    coordinates, ``rays`` the rays of rectified pixels (what the stereo code asks of a view)."""

    rect: QuadricRectification
    view: int

    @property
    def camera(self) -> LinearCamera:
        return self.rect.cam0 if self.view == 0 else self.rect.cam1

    @property
    def width(self) -> int:
        return self.rect.width

    @property
    def height(self) -> int:
        return self.rect.height

    @property
    def type(self) -> str:
        return self.camera.type

    def project(self, points: np.ndarray) -> np.ndarray:
        return self.rect.rectified_coordinates(self.view, points)

    def rays(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.rect.rays(self.view, pixels)


def _centres(W: int, H: int) -> np.ndarray:
    jj, ii = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    return np.stack([ii.ravel(), jj.ravel()], axis=1)


def _source_box(cam: LinearCamera, px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ok = np.isfinite(px).all(1)
    if not ok.any():
        raise RendererError("`rectified`: the resampled view has no source pixel")
    return np.floor(px[ok].min(0)) - 2, np.ceil(px[ok].max(0)) + 2


def source_size(rect: QuadricRectification) -> tuple[int, int]:
    """The film size (columns, rows) of both views' source renders: the larger of the two views' boxes of source
    pixels (a 2-pixel border), :data:`OVERSAMPLE` times finer (one film for both, one compiled kernel)."""
    c = _centres(rect.width, rect.height)
    sizes = []
    for v, cam in ((0, rect.cam0), (1, rect.cam1)):
        lo, hi = _source_box(cam, rect.source_pixels(v, c))
        sizes.append(OVERSAMPLE * (hi - lo))
    Ws, Hs = np.max(sizes, axis=0)
    return int(Ws), int(Hs)


def source_camera(cam: LinearCamera, px: np.ndarray, size: tuple[int, int]) -> tuple[LinearCamera, Any]:
    """``cam`` on a retina :data:`OVERSAMPLE` times finer than its own, of ``size`` (columns, rows) pixels, starting
    2 pixels before its pixel positions ``px`` (N, 2) (it covers them when ``size`` is at least
    :func:`source_size`); and the map from ``cam``'s pixel coordinates to the new camera's array indices (col, row).

    Raises
    ------
    RendererError
        No position of ``px`` is finite (the view shows nothing of camera ``cam``).
    """
    lo, _ = _source_box(cam, px)
    Ws, Hs = (int(s) for s in size)
    src = LinearCamera(cam.map, cam.retina_origin + lo[0] * cam.ex + lo[1] * cam.ey, cam.ex / OVERSAMPLE,
                       cam.ey / OVERSAMPLE, Ws, Hs)
    return src, lambda p: (np.asarray(p) - lo) * OVERSAMPLE - 0.5


def render_resampled(scene_obj: Any, rect: QuadricRectification, view: int, spp: int, seed: int) -> np.ndarray:
    """View ``view``'s rectified image (H, W, 3) float32 linear RGB: camera ``view`` rendered on its
    :func:`source_camera` (the scene's first sensor, a ``linear`` sensor whose film is :func:`source_size`, is moved
    there) and sampled bilinearly at every rectified pixel centre's source position (black where there is none)."""
    from scipy.ndimage import map_coordinates  # heavy: SciPy loads only for resampled pairs

    W, H = rect.width, rect.height
    cam = rect.cam0 if view == 0 else rect.cam1
    sp = rect.source_pixels(view, _centres(W, H))
    sensor = scene_obj.sensors()[0]
    size = tuple(int(v) for v in sensor.film().size())
    src, to_index = source_camera(cam, sp, size)
    set_camera(sensor, src)
    mi.render(scene_obj, spp=spp, seed=seed)
    img = np.asarray(film_channels(sensor.film())["rgb"], dtype=np.float32)
    idx = to_index(sp)
    idx = np.where(np.isfinite(idx), idx, -10.0)  # no source: outside, black
    out = np.stack([map_coordinates(img[..., c], [idx[:, 1], idx[:, 0]], order=1, mode="constant", cval=0.0)
                    for c in range(img.shape[2])], axis=1)
    return out.reshape(H, W, img.shape[2]).astype(np.float32)


def resampled_ground_truth(scene_obj: Any, rect: QuadricRectification, view: int) -> dict[str, np.ndarray]:
    """Exact per-pixel ground truth of a resampled view, as
    :func:`~renderer.products.stereo.truth.dense_ground_truth` gives it for a linear one.

    Each rectified pixel centre's ray (camera ``view``'s ray through its point of the plane, ``rect.rays``) is cast;
    the hit ``X`` is given its rectified coordinates in the other view (``rect.rectified_coordinates``), and the
    other camera's ray through ``X`` is cast: visible when it hits ``X`` first (within ``1e-3`` of the distance,
    + 1e-5 units) from the same side of the surface, and inside the other rectified image. Keys as
    ``dense_ground_truth``'s (``depth``, ``points``, ``corr``, ``status``, ``opposite_side``) and ``proj``
    (H, W, 2): the hit's rectified coordinates in the other view at every hit pixel, occluded or not (the geometric
    disparity). No sensor is used.
    """
    W, H = rect.width, rect.height
    cam, other = (rect.cam0, rect.cam1) if view == 0 else (rect.cam1, rect.cam0)
    o, d = rect.rays(view, _centres(W, H))
    fin = np.isfinite(o).all(1) & np.isfinite(d).all(1)
    o_, d_ = np.where(fin[:, None], o, 0.0), np.where(fin[:, None], d, [0.0, 0.0, 1.0])
    valid, t, nrm, _ = _cast(scene_obj, o_, d_, pad_to=W * H)
    valid &= fin & np.isfinite(t)
    pts = np.where(valid[:, None], o_ + t[:, None] * d_, np.nan)
    depth = np.where(valid, t * np.linalg.norm(d_, axis=1), np.inf)
    status = np.full(W * H, NO_HIT, dtype=np.uint8)
    corr = np.full((W * H, 2), np.nan)
    proj = np.full((W * H, 2), np.nan)
    idx = np.flatnonzero(valid)
    q = rect.rectified_coordinates(1 - view, pts[idx])
    front = other.visible(pts[idx])
    q = np.where(front[:, None], q, np.nan)
    proj[idx] = q
    inside = np.isfinite(q).all(1) & (q[:, 0] >= 0) & (q[:, 0] < W) & (q[:, 1] >= 0) & (q[:, 1] < H)
    status[idx[~inside]] = OUTSIDE
    cand = idx[inside]
    if not len(cand):
        return {"depth": depth.reshape(H, W), "points": pts.reshape(H, W, 3), "corr": corr.reshape(H, W, 2),
                "status": status.reshape(H, W), "opposite_side": np.zeros((H, W), dtype=bool),
                "proj": proj.reshape(H, W, 2)}
    o1, d1 = other.rays(other.project(pts[cand]))
    hv, t1, _, _ = _cast(scene_obj, o1, d1, pad_to=W * H)
    hit = o1 + t1[:, None] * d1
    opposite = mark_visibility(status, corr, cand, pts[cand], o1, hit, hv, nrm[cand], d_[cand], d1, proj[cand])
    return {"depth": depth.reshape(H, W), "points": pts.reshape(H, W, 3), "corr": corr.reshape(H, W, 2),
            "status": status.reshape(H, W), "opposite_side": opposite.reshape(H, W), "proj": proj.reshape(H, W, 2)}


def _disparities(truth: list[dict[str, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """``disp0 = x0 - proj0.x``, ``disp1 = proj1.x - x1`` at every hit pixel (``inf`` where none)."""
    out = []
    for v, gt in enumerate(truth):
        H, W = gt["status"].shape
        x = np.broadcast_to(np.arange(W) + 0.5, (H, W))
        px = gt["proj"][..., 0]
        d = x - px if v == 0 else px - x
        out.append(np.where(np.isfinite(d), d, np.inf))
    return out[0], out[1]


def rows_gap(truth: list[dict[str, np.ndarray]]) -> float:
    """The largest ``|y - corr.y|`` (rectified pixels) over both views' visible pixels: 0 for an exact
    rectification (corresponding points share their row); NaN when no pixel is visible."""
    gaps = []
    for gt in truth:
        H, W = gt["status"].shape
        vis = gt["status"] == VISIBLE
        y = np.broadcast_to((np.arange(H) + 0.5)[:, None], (H, W))
        gaps.append(np.abs(gt["corr"][..., 1] - y)[vis])
    g = np.concatenate(gaps)
    return float(g.max()) if g.size else float("nan")


def _calib(rect: QuadricRectification, disp: np.ndarray) -> str:
    kinds = f"{rect.cam0.type}/{rect.cam1.type}"
    return (f"model={kinds}, resampled through a plane (epipolar quadrics): depth by "
            "QuadricRectification.from_dict(rectification.json quadrics).depth_from_disparity\n"
            f"plane_depth={rect.plane_depth:.10g}\n" + middlebury_range(rect.width, rect.height, disp))


def write_resampled(folder: Path, rect: QuadricRectification, plan: ObliquePlan,
                    truth: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Write a resampled pair's Middlebury files into ``folder`` and return its manifest summary.

    Files: ``disp0.pfm``, ``disp1.pfm`` (``x0 - x1`` at every hit pixel, occluded pixels keeping their geometric
    disparity), ``calib.txt`` (the Middlebury keys that apply: no ``cam0``/``cam1``, ``f``, ``doffs``),
    ``rectification.json`` (``family: quadrics``, ``linear: false``, ``resampled: true``, the plane, the
    quadrics' description for :meth:`~cameras.epipolar.QuadricRectification.from_dict`) and ``resample.npz``
    (``source0``, ``source1`` (H, W, 2): the pixel of ``cam{v}.json`` each rectified pixel centre shows).
    """
    d0, d1 = _disparities(truth)
    write_pfm(folder / "disp0.pfm", d0)
    write_pfm(folder / "disp1.pfm", d1)
    write_text_atomic(folder / "calib.txt", _calib(rect, d0))
    c = _centres(rect.width, rect.height)
    with open(folder / "resample.npz", "wb") as fh:
        np.savez(fh, **{f"source{v}": rect.source_pixels(v, c).reshape(rect.height, rect.width, 2)
                        for v in (0, 1)})
    comp = stereo_compatible(rect.cam0, rect.cam1)
    gap = rows_gap(truth)
    info = {"family": comp.family, "case": comp.case, "linear": False, "resampled": True,
            "method": "each view rendered on its own camera's retina, "
                      f"{OVERSAMPLE}x finer, and resampled bilinearly at the rectified pixels (resample.npz)",
            "kinds": [rect.cam0.type, rect.cam1.type], "plane_depth": rect.plane_depth,
            "oversample": OVERSAMPLE, "max_disparity": plan.max_disparity,
            "rows_max_px": gap if np.isfinite(gap) else None}
    write_text_atomic(folder / "rectification.json",
                      json.dumps(dict(info, quadrics=rect.to_dict(), compatibility=comp.to_dict()), indent=1)
                      + "\n")
    return {k: info[k] for k in ("family", "case", "linear", "resampled", "plane_depth", "max_disparity",
                                 "rows_max_px")}

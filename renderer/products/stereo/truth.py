"""Dense exact ground truth of a stereo pair (depth, points, correspondences, visibility) and calibrations."""

from __future__ import annotations

from typing import Any

import numpy as np

from cameras import LinearCamera

from ...pipeline.check import cast_film_positions, cast_pixel_centres
from ...plugins import set_camera

__all__ = ["STATUS", "NO_HIT", "OUTSIDE", "OCCLUDED", "VISIBLE", "dense_ground_truth", "mark_visibility",
           "opencv_calibration", "middlebury_calib", "middlebury_range", "ray_field", "flow_to_rgb", "flow_wheel"]

#: Status codes of ``status{v}.png`` / ``gt{v}.exr`` (uint8; spread out so the PNG is readable by eye).
NO_HIT, OUTSIDE, OCCLUDED, VISIBLE = 0, 64, 128, 255
STATUS = {NO_HIT: "no hit: the pixel's ray leaves the scene",
          OUTSIDE: "outside the other view: the hit point projects outside its image or behind its retina",
          OCCLUDED: "occluded in the other view: its ray through the projection hits something else first, or hits "
                    "the point from the other side of its surface",
          VISIBLE: "visible in both views"}
#: Occlusion test: the other view's hit must lie within this fraction of the distance (+ 1e-5 units).
SAME_POINT_RTOL = 1e-3



def mark_visibility(status: np.ndarray, corr: np.ndarray, cand: np.ndarray, pts: np.ndarray, origin: np.ndarray,
                    hit: np.ndarray, hit_valid: np.ndarray, normals: np.ndarray, dirs: np.ndarray,
                    dirs_other: np.ndarray, proj: np.ndarray) -> np.ndarray:
    """Classify the candidate pixels ``cand`` (flat indices) of one view by the other view's cast back to their
    points ``pts`` (K, 3): VISIBLE where it hits the same point (within :data:`SAME_POINT_RTOL` of the distance from
    its ray's ``origin``, + 1e-5) on the same side of the surface (``normals . dirs`` and ``normals . dirs_other``
    of one sign: a back face is not "visible"), ``corr`` there set to ``proj`` (K, 2); OCCLUDED otherwise. Writes
    ``status`` and ``corr`` (flat) in place; returns the flat mask of pixels whose other view sees the opposite
    side of their point."""
    scale = np.maximum(np.linalg.norm(pts - origin, axis=1), 1e-6)
    with np.errstate(invalid="ignore"):
        same = hit_valid & (np.linalg.norm(hit - pts, axis=1) <= SAME_POINT_RTOL * scale + 1e-5)
    sides = np.sum(normals * dirs, axis=1) * np.sum(normals * dirs_other, axis=1) > 0
    opposite = np.zeros(status.size, dtype=bool)
    opposite[cand[same & ~sides]] = True
    same &= sides
    status[cand[~same]] = OCCLUDED
    status[cand[same]] = VISIBLE
    corr[cand[same]] = proj[same]
    return opposite

def dense_ground_truth(scene_obj: Any, cam: LinearCamera, other: LinearCamera) -> dict[str, np.ndarray]:
    """Exact per-pixel ground truth of view ``cam`` against view ``other``, by casting rays at pixel centres.

    The scene's ``linear`` sensor is moved to ``cam`` and its own pixel-centre rays are cast (the renderer's
    rays, not the model's); each hit point ``X`` is projected into ``other`` with the closed-form direct
    projection, and ``other``'s own ray through that position is cast: ``X`` is visible there when that ray
    hits ``X`` first (within ``1e-3`` of the distance, + 1e-5 units) *and from the same side of the surface*:
    the signs of ``n . d`` (``n`` the geometric normal at ``X``, ``d`` each view's ray direction) must agree. A
    point that the two views see from opposite sides (a thin wall between them, a non-central view whose rays
    run behind a surface) is :data:`OCCLUDED`: one of them sees its back face, whose shading has nothing to
    do with the other's. The sensor is left at ``other``.

    Parameters
    ----------
    scene_obj : mitsuba.Scene
        A scene whose first sensor is lincam's ``linear`` plugin, of the cameras' film size.
    cam, other : LinearCamera
        The view the ground truth is for, and the other view of the pair (world coordinates).

    Returns
    -------
    dict
        ``depth`` (H, W) float64: distance along the pixel's ray from the retina, ``inf`` where no hit;
        ``zdepth`` (H, W) for pinholes only: the hit's coordinate along the retina normal from the centre
        (OpenCV's z), ``inf`` where no hit; ``points`` (H, W, 3): world hit point (``nan`` where none);
        ``corr`` (H, W, 2): continuous pixel coordinates (x, y) of the hit in ``other`` (pixel (i, j) spans
        [i, i + 1) x [j, j + 1), its centre is (i + 0.5, j + 0.5)), ``nan`` unless visible there; ``status``
        (H, W) uint8: :data:`NO_HIT`, :data:`OUTSIDE`, :data:`OCCLUDED` or :data:`VISIBLE`; ``opposite_side``
        (H, W) bool: the pixels :data:`OCCLUDED` only because ``other`` sees their point from the other side of
        its surface (a diagnostic of viewpoints that leave free space, not written to the dataset).
    """
    W, H = cam.width, cam.height
    sensor = scene_obj.sensors()[0]
    set_camera(sensor, cam)
    centres, pts, valid, nrm, dirs = cast_pixel_centres(scene_obj, cam, normals=True)
    pts = np.where(valid[:, None], pts, np.nan)
    depth = np.full(W * H, np.inf)
    depth[valid] = np.linalg.norm(pts[valid] - cam.retina_points(centres[valid]), axis=1)
    status = np.full(W * H, NO_HIT, dtype=np.uint8)
    corr = np.full((W * H, 2), np.nan)
    idx = np.flatnonzero(valid)
    q = other.project(pts[idx])
    inside = np.all(np.isfinite(q), axis=1) & other.in_image(q) & other.visible(pts[idx])
    status[idx[~inside]] = OUTSIDE
    cand, qc = idx[inside], q[inside]
    set_camera(sensor, other)
    hit, hv, _, dir_other = cast_film_positions(scene_obj, qc / [other.width, other.height],
                                                pad_to=other.width * other.height, normals=True)
    opposite = mark_visibility(status, corr, cand, pts[cand], other.retina_points(qc), hit, hv, nrm[cand],
                               dirs[cand], dir_other, qc)
    out = {"depth": depth.reshape(H, W), "points": pts.reshape(H, W, 3), "corr": corr.reshape(H, W, 2),
           "status": status.reshape(H, W), "opposite_side": opposite.reshape(H, W)}
    if cam.type == "pinhole":
        C = cam.centre[:3]
        z = np.full(W * H, np.inf)
        z[valid] = (pts[valid] - C) @ cam.normal
        out["zdepth"] = z.reshape(H, W)
    return out


def opencv_calibration(cam: LinearCamera) -> dict[str, Any] | None:
    """OpenCV-convention calibration of a pinhole camera: ``K``, ``R``, ``t``, zero distortion.

    A world point ``X`` maps to ``x_cam = R X + t`` (x right, y down, z forward along the retina normal) and to
    the OpenCV pixel ``(u, v, 1) ~ K x_cam``, whose pixel centres are at integers: ``u = px - 0.5``,
    ``v = py - 0.5`` for lincam's continuous pixel coordinates (centres at + 0.5).

    With the centre ``C``, ``R = [ex/|ex|; n x ex/|ex|; n]`` and ``t = -R C``; the retina point of pixel
    ``(px, py)`` is ``o + px ex + py ey``, whose camera coordinates over its depth ``d = n . (o - C)`` are
    ``B (px, py, 1)`` with ``B = [R ex, R ey, R (o - C)] / d``, so ``K = S B^-1`` with ``S`` the half-pixel
    shift. Returns None for cameras without a finite centre in front of which the retina lies (non-pinholes,
    orthographic, ``d <= 0``).
    """
    if cam.type != "pinhole":
        return None
    C = cam.centre[:3]
    n = cam.normal
    d = float((cam.retina_origin - C) @ n)
    if not d > 0:
        return None
    r1 = cam.ex / np.linalg.norm(cam.ex)
    R = np.stack([r1, np.cross(n, r1), n])
    t = -R @ C
    B = np.stack([R @ cam.ex, R @ cam.ey, R @ (cam.retina_origin - C)], axis=1) / d
    K = np.array([[1.0, 0, -0.5], [0, 1, -0.5], [0, 0, 1]]) @ np.linalg.inv(B)
    K /= K[2, 2]
    K[np.abs(K) < 1e-12 * np.abs(K).max()] = 0.0  # rounding residue (e.g. the skew of square pixels)
    return {"convention": "OpenCV: x_cam = R X + t; (u, v, 1) ~ K x_cam; pixel centres at integers "
                          "(u = px - 0.5 in lincam's coordinates)",
            "K": K.tolist(), "R": R.tolist(), "t": t.tolist(), "dist": [0.0] * 5,
            "width": cam.width, "height": cam.height}


def middlebury_calib(cam0: LinearCamera, cam1: LinearCamera, disp: np.ndarray) -> str:
    """``calib.txt`` of a rectified pinhole pair in the Middlebury 2014 layout (``Z = baseline f / (d + doffs)``).

    ``cam0``/``cam1`` are the OpenCV intrinsics (pixel centres at integers), ``doffs`` the difference of
    their principal points' x, ``baseline`` in scene units; ``vmin``/``vmax`` bound the finite disparities
    of ``disp`` and ``ndisp`` is a conservative bound (the next multiple of 16 above ``vmax``).
    """
    c0, c1 = opencv_calibration(cam0), opencv_calibration(cam1)
    if c0 is None or c1 is None:
        raise ValueError("middlebury_calib: both views must be pinholes with the retina in front of the centre")
    K0, K1 = np.array(c0["K"]), np.array(c1["K"])
    B = float(np.linalg.norm(cam1.centre[:3] - cam0.centre[:3]))

    def mat(K: np.ndarray) -> str:
        return "[" + "; ".join(" ".join(f"{v:.10g}" for v in row) for row in K) + "]"

    return (f"cam0={mat(K0)}\ncam1={mat(K1)}\ndoffs={_clean(K1[0, 2] - K0[0, 2], K0[0, 2]):.10g}\nbaseline={B:.10g}\n"
            + middlebury_range(cam0.width, cam0.height, disp))


def middlebury_range(width: int, height: int, disp: np.ndarray) -> str:
    """The size and disparity-range lines every ``calib.txt`` ends with: ``width``, ``height``, ``ndisp`` (the next
    multiple of 16 above ``vmax``), ``isint=0``, ``vmin``/``vmax`` (floor/ceil of the finite values of ``disp``),
    ``dyavg=0``, ``dymax=0`` (the rows are exact)."""
    fin = disp[np.isfinite(disp)]
    vmin, vmax = (float(np.floor(fin.min())), float(np.ceil(fin.max()))) if fin.size else (0.0, 0.0)
    return (f"width={width}\nheight={height}\nndisp={int(16 * (np.ceil(max(vmax, 1) / 16)))}\nisint=0\n"
            f"vmin={vmin:.10g}\nvmax={vmax:.10g}\ndyavg=0\ndymax=0\n")


def _clean(x: float, scale: float) -> float:
    return 0.0 if abs(x) < 1e-9 * max(abs(scale), 1.0) else float(x)


def ray_field(cam: LinearCamera) -> dict[str, np.ndarray]:
    """The camera's rays at pixel centres (float64): ``origins`` (H, W, 3) on the retina, unit ``directions`` (any
    view with ``width``, ``height`` and ``rays``: a resampled view's rectified pixels too)."""
    jj, ii = np.meshgrid(np.arange(cam.height) + 0.5, np.arange(cam.width) + 0.5, indexing="ij")
    o, d = cam.rays(np.stack([ii.ravel(), jj.ravel()], axis=1))
    return {"origins": o.reshape(cam.height, cam.width, 3), "directions": d.reshape(cam.height, cam.width, 3)}


def flow_to_rgb(flow: np.ndarray, max_flow: float | None = None) -> np.ndarray:
    """Colour-code a flow field (H, W, 2) as 8-bit RGB (H, W, 3): hue = direction, saturation = length.

    The colour wheel of optical-flow papers: right is red, down yellow-green, left cyan, up blue-violet
    (image coordinates: y down); a length of ``max_flow`` (default: the 99th percentile of the lengths) or
    more is fully saturated; ``nan`` flow is black.
    """
    f = np.asarray(flow, dtype=np.float64)
    ok = np.all(np.isfinite(f), axis=-1)
    mag = np.hypot(f[..., 0], f[..., 1])
    if max_flow is None:
        max_flow = float(np.percentile(mag[ok], 99)) if ok.any() else 1.0
    h = np.where(ok, (np.arctan2(f[..., 1], f[..., 0]) / (2 * np.pi)) % 1.0, 0.0)
    s = np.where(ok, np.clip(mag / max(max_flow, 1e-12), 0, 1), 0.0)
    v = np.ones_like(s)
    i = np.floor(h * 6).astype(int) % 6
    fr = h * 6 - np.floor(h * 6)
    p, q, t = v * (1 - s), v * (1 - s * fr), v * (1 - s * (1 - fr))
    rgb = np.choose(i[..., None], [np.stack(c, -1) for c in ((v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v),
                                                             (v, p, q))])
    rgb[~ok] = 0
    return np.round(np.nan_to_num(rgb) * 255).astype(np.uint8)


def flow_wheel(size: int = 64) -> np.ndarray:
    """The legend of :func:`flow_to_rgb`: a (size, size, 3) disc whose colour is that of the flow from its
    centre (full saturation at the rim), black outside."""
    c = (size - 1) / 2
    y, x = np.mgrid[0:size, 0:size] - c
    f = np.stack([x, y], -1) / c
    out = flow_to_rgb(f, 1.0)
    out[np.hypot(x, y) > c] = 0
    return out

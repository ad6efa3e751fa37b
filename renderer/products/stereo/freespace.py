"""Free space for a stereo pair's viewpoints: every view's rays must start in the scene's free space.

A linear camera's rays start on its retina. A non-central retina is wide (a pushbroom's is as wide as what a
pinhole sees of the target plane), and a view moved by a random baseline may put part of it behind a wall of the
scene: those rays first meet the wall from behind and the render shows its back face (black with one-sided
materials), or they start inside a closed object, or right in front of a surface. The ground truth labels such
points correctly (:func:`~renderer.products.stereo.truth.dense_ground_truth` requires the same side of the
surface), but the pair is then a bad stereo pair. :func:`free_space` measures it on a grid of each view's rays cast
from their retina origins into the loaded scene, and :func:`cameras_in_free_space` redraws a pair's viewpoint
(seeded, a bounded number of tries) until both views are in free space.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cameras import LinearCamera
from cameras.errors import CameraError

from ...errors import RendererError
from .casting import FREE_SPACE_GRID, _cast, _grid_pixels, grid_hits
from .rectified import rectification_of
from .truth import SAME_POINT_RTOL

__all__ = ["FreeSpace", "free_space", "grid_hits", "cameras_in_free_space", "shrunk", "scene_diagonal",
           "FREE_SPACE_GRID", "MAX_BAD_FRACTION", "NEAR_FRACTION", "MAX_REDRAWS", "SHRINK_FACTORS",
           "MAX_OPPOSITE_FRACTION", "opposite_sides"]

#: A view is in free space when at most this fraction of its grid rays hit a one-sided back face or hit too near.
MAX_BAD_FRACTION = 0.002
#: "Too near": a first hit closer to the retina than this fraction of the scene's bounding-box diagonal.
NEAR_FRACTION = 1e-3
#: Redraws of a pair's viewpoint (after the first draw) before the best one found is kept.
MAX_REDRAWS = 12


@dataclass(frozen=True)
class FreeSpace:
    """How many of a view's grid rays do not start in free space.

    Attributes
    ----------
    rays : int
        Rays cast (the grid's size).
    back : int
        Rays whose first hit is the back face of a one-sided surface (``n . d > 0`` with ``n`` the geometric
        normal, ``d`` the ray direction, and a material without a back side): what the render shows black.
    back_twosided : int
        Rays whose first hit is the back face of a two-sided surface (rendered normally; not counted as bad).
    near : int
        Rays whose first hit lies within ``near_distance`` of the retina.
    hidden : int
        Rays whose retina point is hidden from the reference point (a surface lies between them).
    bad : int
        Rays hitting a one-sided back face or too near (each counted once).
    near_distance : float
        The "too near" distance, scene units.
    """

    rays: int
    back: int
    back_twosided: int
    near: int
    hidden: int
    bad: int
    near_distance: float

    @property
    def fraction(self) -> float:
        """``bad / rays``."""
        return self.bad / self.rays if self.rays else 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary."""
        return {"rays": self.rays, "back": self.back, "back_twosided": self.back_twosided, "near": self.near,
                "hidden": self.hidden, "bad_fraction": round(self.fraction, 6), "near_distance": self.near_distance}


def scene_diagonal(scene_obj: Any) -> float:
    """The length of the diagonal of the scene's bounding box (scene units); ``nan`` when Mitsuba reports none
    (it can for shapes it merged into one mesh)."""
    bb = scene_obj.bbox()
    d = float(np.linalg.norm(np.array(bb.max, dtype=float).ravel() - np.array(bb.min, dtype=float).ravel()))
    return d if np.isfinite(d) and bb.valid() else float("nan")


def _near_distance(scene_obj: Any) -> float | None:
    d = scene_diagonal(scene_obj)
    return NEAR_FRACTION * d if np.isfinite(d) else None


def free_space(scene_obj: Any, cam: LinearCamera, *, reference: np.ndarray | None = None,
               grid: tuple[int, int] = FREE_SPACE_GRID, near: float | None = None) -> FreeSpace:
    """Cast a grid of ``cam``'s rays from their retina origins into ``scene_obj`` and count those not in free space.

    A grid ray is *bad* when its first hit is the back face of a one-sided surface (it starts behind a wall or
    inside a closed object: the render shows the back face), when it hits within ``near`` of its retina point,
    or, with ``reference`` (a point known to be in free space, e.g. the scene's nominal eye), when the segment
    from ``reference`` to its retina point crosses a surface (the retina point lies beyond a wall, under the
    ground, inside an object, even where its ray then meets nothing). The rays are the camera model's
    (``cam.rays``, origin on the retina), cast with ``scene.ray_intersect``; the scene's sensor is not used.

    Parameters
    ----------
    scene_obj : mitsuba.Scene
        The loaded scene (a vectorized variant, ``llvm_*`` or ``cuda_*``; scalar variants work, slowly).
    cam : LinearCamera
        The view, in world coordinates.
    reference : (3,) array_like, optional
        A point in the scene's free space from which every retina point should be in plain sight.
    grid : (int, int)
        Columns and rows of the pixel grid whose centres are cast.
    near : float, optional
        The "too near" distance (default :data:`NEAR_FRACTION` of the scene's bounding-box diagonal, or of the
        median distance of this view's grid hits when Mitsuba reports no bounding box).

    Returns
    -------
    FreeSpace
    """
    gx, gy = (int(g) for g in grid)
    if gx < 1 or gy < 1:
        raise ValueError(f"`grid`: expected two positive integers (columns, rows), got {grid!r}")
    o, d = cam.rays(_grid_pixels(cam, (gx, gy)))
    ok = np.all(np.isfinite(o), axis=1) & np.all(np.isfinite(d), axis=1)
    o, d = np.where(ok[:, None], o, 0.0), np.where(ok[:, None], d, [0.0, 0.0, 1.0])
    valid, t, n, two_sided = _cast(scene_obj, o, d)
    valid &= ok
    if near is None:
        near = _near_distance(scene_obj)
    if near is None:  # no bounding box: the fraction of this view's median hit distance
        near = NEAR_FRACTION * float(np.median(t[valid])) if valid.any() else 0.0
    near_d = float(near)
    behind = valid & (np.sum(n * d, axis=1) > 0)
    back, back2 = behind & ~two_sided, behind & two_sided
    too_near = valid & (t < near_d)
    bad = back | too_near | ~ok
    hidden = np.zeros(len(o), dtype=bool)
    if reference is not None:
        r = np.asarray(reference, dtype=np.float64).reshape(3)
        seg = o - r
        length = np.linalg.norm(seg, axis=1)
        far = length > near_d
        u = np.where(far[:, None], seg / np.where(far, length, 1.0)[:, None], [0.0, 0.0, 1.0])
        hv, ht, _, _ = _cast(scene_obj, np.broadcast_to(r, o.shape), u)
        hidden = far & hv & (ht < length - near_d)
        bad |= hidden
    return FreeSpace(rays=gx * gy, back=int(back.sum()), back_twosided=int(back2.sum()), near=int(too_near.sum()),
                     hidden=int(hidden.sum()), bad=int(bad.sum()), near_distance=near_d)


def opposite_sides(scene_obj: Any, cam: LinearCamera, other: LinearCamera, *,
                   grid: tuple[int, int] = FREE_SPACE_GRID) -> tuple[int, int]:
    """On a grid of ``cam``'s pixels, how many hit points ``other`` sees from the other side of their surface.

    The test of :func:`~renderer.products.stereo.truth.dense_ground_truth` on a grid: a hit point ``X`` of a grid
    ray of ``cam`` is *seen by both* when ``other``'s ray through its projection hits ``X`` first (within
    :data:`~renderer.products.stereo.truth.SAME_POINT_RTOL` of the distance, + 1e-5 units); it is seen from
    *opposite sides* when, moreover, the two rays' ``n . d`` differ in sign. A few of ``other``'s rays grazing the
    back of a wall can see a large part of ``cam``'s image that way, which a per-view count of back-face rays
    misses.

    Returns
    -------
    opposite, seen : int
        Grid points seen from opposite sides, and grid points seen by both (``opposite`` included).
    """
    o, d = cam.rays(_grid_pixels(cam, grid))
    ok = np.all(np.isfinite(o), axis=1) & np.all(np.isfinite(d), axis=1)
    o, d = np.where(ok[:, None], o, 0.0), np.where(ok[:, None], d, [0.0, 0.0, 1.0])
    valid, t, n, _ = _cast(scene_obj, o, d)
    valid &= ok
    X = o + t[:, None] * d
    idx = np.flatnonzero(valid)
    if not len(idx):
        return 0, 0
    q = other.project(X[idx])
    inside = np.all(np.isfinite(q), axis=1) & other.in_image(q) & other.visible(X[idx])
    idx, q = idx[inside], q[inside]
    if not len(idx):
        return 0, 0
    o1, d1 = other.rays(q)
    hv, t1, _, _ = _cast(scene_obj, o1, d1, pad_to=len(o))
    hit = o1 + t1[:, None] * d1
    scale = np.maximum(np.linalg.norm(X[idx] - o1, axis=1), 1e-6)
    same = hv & (np.linalg.norm(hit - X[idx], axis=1) <= SAME_POINT_RTOL * scale + 1e-5)
    nn = n[idx]
    opposite = same & (np.sum(nn * d[idx], axis=1) * np.sum(nn * d1, axis=1) <= 0)
    return int(opposite.sum()), int(same.sum())


def shrunk(cam: LinearCamera, factor: float) -> LinearCamera:
    """``cam`` with its retina scaled by ``factor`` about its centre: the same map (the same family of rays, the
    same kind), the same pixel count, a smaller retina (for a pinhole a longer focal length: a centred crop)."""
    if not 0 < factor <= 1:
        raise ValueError(f"`factor`: expected a scale in (0, 1], got {factor!r}")
    W, H = cam.width, cam.height
    c = cam.retina_origin + 0.5 * W * cam.ex + 0.5 * H * cam.ey
    ex, ey = factor * cam.ex, factor * cam.ey
    return LinearCamera(cam.map, c - 0.5 * W * ex - 0.5 * H * ey, ex, ey, W, H)


#: Retina scales tried, largest first, when no redraw of a pair is in free space.
SHRINK_FACTORS = (0.9, 0.8, 0.7, 0.6, 0.5)
#: A pair is kept when at most this share of the grid points seen by both views is seen from opposite sides.
MAX_OPPOSITE_FRACTION = 0.005


def cameras_in_free_space(scene_obj: Any, cams: tuple, redraw: Callable[[int], tuple], *,
                          reference: np.ndarray | None = None, tries: int = MAX_REDRAWS,
                          max_fraction: float = MAX_BAD_FRACTION, max_opposite: float = MAX_OPPOSITE_FRACTION,
                          grid: tuple[int, int] = FREE_SPACE_GRID,
                          shrink: tuple[float, ...] = SHRINK_FACTORS,
                          adjust: Callable[[tuple], tuple] | None = None,
                          rebuild: Callable[[tuple, float], tuple] | None = None,
                          extra_score: Callable[[tuple], float] | None = None) -> tuple[tuple, dict[str, Any]]:
    """A pair's cameras whose two views are in free space: ``cams`` if they are, else the first redraw that is.

    A draw passes when each view has at most ``max_fraction`` bad grid rays (:func:`free_space`: one-sided back
    faces, too-near hits, retina points hidden from ``reference``) and at most ``max_opposite`` of the grid points
    seen by both views are seen from opposite sides (:func:`opposite_sides`, both ways). When neither ``cams`` nor
    any of the ``tries`` redraws passes, the draw with the lowest score (the worst of those measures, each over its
    limit) is kept and both retinas are scaled about their centres by the largest factor of ``shrink`` that makes
    it pass (:func:`shrunk`: the same maps, a smaller field of view). A rectified pair (``cams`` of 4 items, the
    fourth its ``RectifiedPair``) stays rectified: scaled about their centres, the two retinas stay in their common
    plane with shared rows, and the ``RectifiedPair`` is rebuilt for them
    (:func:`~renderer.products.stereo.rectified.rectification_of`, which checks that ``rectify`` gives back these
    very cameras). When nothing passes, the best draw is kept and the summary says so.

    Parameters
    ----------
    scene_obj : mitsuba.Scene
        The pair's loaded scene.
    cams : tuple
        What :func:`~renderer.products.stereo.dataset.pair_cameras` returned: ``(cam0, cam1, T, ...)``.
    redraw : callable
        ``redraw(k)`` for ``k = 1 .. tries`` returns another draw of the same form (the caller seeds it with
        ``k``, so the result does not depend on the machine or the process); a draw that raises
        :class:`~renderer.errors.RendererError` is skipped.
    reference : (3,) array_like, optional
        A point in the scene's free space (the scene's nominal eye): see :func:`free_space`.
    tries : int
        Redraws at most.
    max_fraction : float
        Largest fraction of a view's grid rays allowed to be bad (:class:`FreeSpace`).
    max_opposite : float
        Largest share of the grid points seen by both views allowed to be seen from opposite sides.
    grid : (int, int)
        Rays cast per view (:func:`free_space`).
    shrink : tuple of float
        Retina scales tried, in order, after the redraws (empty: none).
    adjust : callable, optional
        Applied to each shrunk draw before it is checked (a mixed rectified pair: view 1's columns matched to view
        0's again, ``renderer.products.stereo.rectified.matched_columns``); a draw it refuses is skipped.
    rebuild : callable, optional
        ``rebuild(draw, factor)``: the draw with its view scaled by ``factor`` (a resampled oblique pair is planned
        anew from its smaller view, ``renderer.products.stereo.resampled.shrunk_draw``); by default both retinas
        are scaled (:func:`shrunk`) and a rectified pair's ``RectifiedPair`` rebuilt.
    extra_score : callable, optional
        A further requirement on a draw in free space, as a score (at most 1 passes; a mixed rectified pair: a
        matcher can use it, ``renderer.products.stereo.rectified.match_score``): redraws and smaller retinas are
        then sought until both pass. Free space comes first: a draw in free space beats one that is not, whatever
        their scores; among draws in free space the lower score wins. The summary adds ``extra_score`` (the kept
        draw's; None when it is not in free space) and ``extra_passed``.

    Returns
    -------
    cams : tuple
        The chosen draw.
    summary : dict
        ``redraws`` (the index of the kept draw, 0 for ``cams``), ``retina_scale`` (1.0 unless shrunk),
        ``in_free_space`` (False when nothing passed), the limits, ``first_opposite`` and ``opposite`` (the first
        and the kept draw's opposite-side share), and both views' :meth:`FreeSpace.to_dict` (``view0``,
        ``view1``) for the kept draw and ``first_bad_fraction`` (the first draw's worse view).
    """
    if not 0 < max_fraction < 1 or not 0 < max_opposite < 1:
        raise ValueError(f"`max_fraction`, `max_opposite`: expected fractions in (0, 1), got {max_fraction!r}, "
                         f"{max_opposite!r}")
    near = _near_distance(scene_obj)

    extras: dict[int, float] = {}

    def check(draw: tuple) -> tuple[tuple[int, float], tuple[FreeSpace, ...], float]:
        """``(key, fs, opp)``: ``key`` orders draws, free space first: ``(0, extra)`` for a draw in free space
        (``extra``: its extra score, 0 without one), ``(1, free)`` otherwise (``free``: the worse of a view's bad
        rays and the opposite-side share, each over its own limit)."""
        fs = tuple(free_space(scene_obj, c, reference=reference, grid=grid, near=near) for c in draw[:2])
        sides = [opposite_sides(scene_obj, a, b, grid=grid) for a, b in ((draw[0], draw[1]), (draw[1], draw[0]))]
        opp = max(op / se if se else 0.0 for op, se in sides)
        free = max(max(f.fraction for f in fs) / max_fraction, opp / max_opposite)
        if free > 1:
            return (1, free), fs, opp
        if extra_score is not None:
            extras[id(draw)] = float(extra_score(draw))
        return (0, extras.get(id(draw), 0.0)), fs, opp

    def passes(key: tuple[int, float]) -> bool:
        return key[0] == 0 and key[1] <= 1

    first = check(cams)
    best = (first, 0, cams)
    for k in range(1, int(tries) + 1):
        if passes(best[0][0]):
            break
        try:
            draw = redraw(k)
        except RendererError:  # a redraw with no pair of this kind (e.g. no linear rectification): the next one
            continue
        res = check(draw)
        if res[0] < best[0][0]:
            best = (res, k, draw)
    (key, fs, opp), k, draw = best
    scale, fallback = 1.0, None
    for f in shrink if not passes(key) else ():
        if rebuild is None:
            a, b = shrunk(draw[0], f), shrunk(draw[1], f)
        if rebuild is not None or len(draw) > 3:
            try:  # a rectified pair: both retinas stay in one plane with shared rows, rebuilt exactly
                trial = rebuild(draw, f) if rebuild is not None else \
                    (a, b, draw[2], rectification_of(a, b)) + tuple(draw[4:])
                trial = adjust(trial) if adjust is not None else trial
            except (RendererError, CameraError):
                continue
        else:
            trial = (a, b) + tuple(draw[2:])
        res = check(trial)
        if passes(res[0]):
            (key, fs, opp), draw, scale, fallback = res, trial, float(f), None
            break
        if key[0] == 1 and res[0][0] == 0 and fallback is None:  # in free space at least: kept if nothing passes
            fallback = (res, trial, float(f))
    if fallback is not None:
        (key, fs, opp), draw, scale = fallback
    free = max(max(f.fraction for f in fs) / max_fraction, opp / max_opposite)
    summary = {"redraws": k, "retina_scale": scale, "in_free_space": bool(free <= 1),
               "max_bad_fraction": max_fraction, "max_opposite": max_opposite,
               "first_bad_fraction": round(max(f.fraction for f in first[1]), 6),
               "first_opposite": round(first[2], 6), "opposite": round(opp, 6),
               "view0": fs[0].to_dict(), "view1": fs[1].to_dict()}
    if extra_score is not None:  # scored only in free space
        extra = extras.get(id(draw), float("nan"))
        summary.update(extra_score=round(extra, 4) if np.isfinite(extra) else None, extra_passed=bool(extra <= 1))
    return draw, summary

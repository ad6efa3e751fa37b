"""Planning a stereo dataset: its typed settings, and each pair's kinds, scene, split, viewpoint and cameras.

:class:`StereoSettings` is what ``dataset.json`` records under ``settings`` (validated in one place, when
made); :func:`pair_plan` turns it and a pair index into the pair's manifest entry, :func:`pair_cameras` into
the pair's two cameras. Nothing here renders or writes files.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import InitVar, dataclass, field, fields, replace
from itertools import product
from typing import Any

import numpy as np

import cameras
import scenes
from cameras import LinearCamera

from ...errors import RendererError, UnknownSceneError
from ...pipeline.limits import check_render_size, check_seed
from ...pipeline.scene import SceneSource, resolve_scene
from .rectified import RESAMPLED_KINDS, check_rectified_kind_pairs, pinhole_rectification, rectified_cameras
from .resampled import ObliquePlan, oblique_draw

__all__ = ["StereoSettings", "DEFAULT_SCENES", "DEFAULT_BASELINE", "VIEWPOINTS", "SPLITS", "pair_plan",
           "scene_split", "pair_cameras", "check_scenes", "mixed_pencil_twist"]

DEFAULT_SCENES = ("checker-room", "cornell-box", "street")
#: Baseline defaults: a fraction of the viewing distance (``baseline_in="depth"``).
DEFAULT_BASELINE = (0.03, 0.08)
VIEWPOINTS = ("default", "random")
SPLITS = ("train", "val", "test")
#: The settings a rerun must repeat to extend or complete a dataset.
_SAME_SETTINGS = ("kinds", "scenes", "width", "height", "spp", "seed", "stride", "variant", "rectified", "rays", "flow",
                  "baseline", "baseline_in", "viewpoints", "kind_pairs", "kind_sampling", "split", "split_by")


def _kind_pairs(kinds: Sequence[str]) -> list[tuple[str, str]]:
    return list(product(kinds, kinds))


@dataclass(frozen=True)
class StereoSettings:
    """The settings of a stereo dataset, checked when made: what ``dataset.json`` records under ``settings``
    (:meth:`to_dict`), what every pair is planned from (:func:`pair_plan`) and what a rerun must repeat.

    Defaults and normal forms are those of :func:`renderer.products.stereo.generate`: ``kinds`` defaults to
    every kind (``("pinhole",)`` with ``rectified``), ``scenes`` to :data:`DEFAULT_SCENES` (XML files as
    absolute paths), ``baseline`` to :data:`DEFAULT_BASELINE`; sequences become tuples, numbers floats.

    Parameters
    ----------
    pairs : int
        Number of pairs (> 0).
    kinds, scenes : sequence of str, optional
        Camera kinds (:data:`cameras.VIEW_KINDS`) and scenes (standard names, ``random``, or XML files).
    width, height, spp, seed, stride : int
        Each view's size and samples per pixel, the dataset's seed, the match stride (1 .. the smaller side).
    variant : str, optional
        The Mitsuba variant recorded in the manifest (``per-worker`` under Ray).
    rectified, rays, flow : bool
        Rectified pairs (same-kind or mixed); also write ray fields; also write optical flow.
    baseline : (float, float), optional
        MIN, MAX in fractions of the viewing distance (``baseline_in="depth"``, at most 1) or scene units.
    baseline_in : {"depth", "scene"}
    viewpoints : {"default", "random"}
    kind_pairs : sequence of (str, str), optional
        Ordered kind pairs (default: every ordered pair of ``kinds``).
    kind_sampling : {"cycle", "random"}
    split : (float, float, float), optional
        TRAIN, VAL, TEST fractions (>= 0, summing to 1).
    split_by : {"pair", "scene"}
        ``"scene"`` needs ``split``; recorded as ``None`` without splits.
    worker_variant : str, optional
        The variant a worker process sets before its first pair (not recorded, not compared).
    explicit_kinds : bool
        ``kinds`` was given by the caller (refused together with ``kind_pairs``); not stored.

    Raises
    ------
    RendererError
        The first setting that is wrong, by name, with what was expected and what was given.
    """

    pairs: int = 4
    kinds: tuple[str, ...] | None = None
    scenes: tuple[str, ...] | None = None
    width: int = 320
    height: int = 240
    spp: int = 64
    seed: int = 0
    stride: int = 1
    variant: str | None = None
    rectified: bool = False
    rays: bool = False
    flow: bool = False
    baseline: tuple[float, float] | None = None
    baseline_in: str = "depth"
    viewpoints: str = "default"
    kind_pairs: tuple[tuple[str, str], ...] | None = None
    kind_sampling: str = "cycle"
    split: tuple[float, float, float] | None = None
    split_by: str = "pair"
    worker_variant: str | None = field(default=None, compare=False)
    explicit_kinds: InitVar[bool] = False

    def __post_init__(self, explicit_kinds: bool) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("kinds", tuple(self.kinds or (["pinhole"] if self.rectified else cameras.VIEW_KINDS)))
        put("kind_pairs", tuple(tuple(p) for p in self.kind_pairs) if self.kind_pairs is not None else None)
        put("baseline", tuple(float(x) for x in (self.baseline or DEFAULT_BASELINE)))
        put("split", tuple(float(x) for x in self.split) if self.split is not None else None)
        kinds, kind_pairs, baseline, split = self.kinds, self.kind_pairs, self.baseline, self.split
        for name, given in (("kinds", kinds), ("kind_pairs", tuple(k for p in (kind_pairs or ()) for k in p))):
            bad = [k for k in given if k not in cameras.VIEW_KINDS]
            if bad:
                raise RendererError(f"`{name}`: unknown kind {bad[0]!r}; valid: {', '.join(cameras.VIEW_KINDS)}")
        if kind_pairs is not None and explicit_kinds:
            raise RendererError("`kind_pairs` and `kinds`: give one of them (kind_pairs lists the ordered pairs "
                                "itself)")
        if kind_pairs is not None and (not kind_pairs or any(len(p) != 2 for p in kind_pairs)):
            raise RendererError(f"`kind_pairs`: expected ordered pairs of kinds such as two-slit/pencil, got "
                                f"{list(kind_pairs)}")
        if self.baseline_in not in ("depth", "scene"):
            raise RendererError(f"`baseline_in`: expected 'depth' (fractions of the viewing distance) or 'scene' "
                                f"(scene units), got {self.baseline_in!r}")
        if len(baseline) != 2:
            raise RendererError(f"`baseline`: expected MIN,MAX (two numbers), got "
                                f"{','.join(f'{x:g}' for x in baseline)}")
        lo, hi = baseline
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
            raise RendererError(f"`baseline`: expected MIN,MAX with 0 < MIN <= MAX, got {lo},{hi}")
        if self.baseline_in == "depth" and hi > 1:
            raise RendererError(f"`baseline`: a baseline relative to the depth must be at most 1 (the viewing "
                                f"distance), got {hi}; give scene units with --baseline-in scene "
                                "(baseline_in='scene')")
        if self.viewpoints not in VIEWPOINTS:
            raise RendererError(f"`viewpoints`: expected one of {', '.join(VIEWPOINTS)}, got {self.viewpoints!r}")
        if self.kind_sampling not in ("cycle", "random"):
            raise RendererError(f"`kind_sampling`: expected 'cycle' or 'random', got {self.kind_sampling!r}")
        if self.rectified:  # same-kind or mixed pairs of RECTIFIED_KINDS only, refused before any work with the reason
            check_rectified_kind_pairs(self.pair_kinds)
        if split is not None:
            if len(split) != 3 or not all(np.isfinite(x) and x >= 0 for x in split) or abs(sum(split) - 1) > 1e-9:
                raise RendererError(f"`split`: expected three fractions TRAIN,VAL,TEST >= 0 summing to 1, got "
                                    f"{split}")
        if self.split_by not in ("pair", "scene"):
            raise RendererError(f"`split_by`: expected 'pair' or 'scene', got {self.split_by!r}")
        if self.split_by == "scene" and split is None:
            raise RendererError("`split_by`: 'scene' needs `split` fractions (--split TRAIN,VAL,TEST)")
        names = list(self.scenes or DEFAULT_SCENES)
        for s in names:
            try:
                resolve_scene(s).check()
            except UnknownSceneError:
                raise RendererError(f"`scenes`: unknown scene {s!r}: not a standard scene "
                                    f"({', '.join(scenes.SCENES)}) and not a Mitsuba XML file") from None
        put("scenes", tuple(resolve_scene(s).absolute().name for s in names))  # files as absolute paths
        if self.pairs <= 0:
            raise RendererError(f"`pairs`: expected a positive number, got {self.pairs}")
        check_seed(self.seed, "`seed`")
        check_render_size(self.width, self.height, self.spp, what="stereo view")
        if not isinstance(self.stride, int) or not 1 <= self.stride <= min(self.width, self.height):
            raise RendererError(f"`stride`: expected an integer in [1, {min(self.width, self.height)}] (at most the "
                                f"image's smaller side, {self.width}x{self.height}), got {self.stride!r}")
        for name in ("rectified", "rays", "flow"):
            put(name, bool(getattr(self, name)))

    @property
    def pair_kinds(self) -> list[tuple[str, str]]:
        """The ordered kind pairs the pairs cycle through (or are drawn from): ``kind_pairs``, else every
        ordered pair of ``kinds``."""
        return list(self.kind_pairs) if self.kind_pairs else _kind_pairs(self.kinds)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``dataset.json``'s ``settings`` (lists, ``None`` for what is not set)."""
        return {"pairs": self.pairs, "kinds": list(self.kinds), "scenes": list(self.scenes), "width": self.width,
                "height": self.height, "spp": self.spp, "seed": self.seed, "stride": self.stride,
                "variant": self.variant, "rectified": self.rectified, "rays": self.rays, "flow": self.flow,
                "baseline": list(self.baseline), "baseline_in": self.baseline_in, "viewpoints": self.viewpoints,
                "kind_pairs": [list(p) for p in self.kind_pairs] if self.kind_pairs else None,
                "kind_sampling": self.kind_sampling, "split": list(self.split) if self.split else None,
                "split_by": self.split_by if self.split else None}

    def same_settings(self) -> dict[str, Any]:
        """The part of :meth:`to_dict` a rerun must repeat (compared with a dataset's and each pair's record)."""
        d = self.to_dict()
        return {k: d[k] for k in _SAME_SETTINGS}

    @classmethod
    def of(cls, settings: StereoSettings | Mapping[str, Any]) -> StereoSettings:
        """``settings`` as :class:`StereoSettings`: itself, or made from a mapping of its fields (the keys of
        ``dataset.json``'s ``settings``; missing keys take their defaults, ``split_by: null`` means ``"pair"``).

        Raises
        ------
        RendererError
            A key that is not a setting, or a setting that is wrong.
        """
        if isinstance(settings, cls):
            return settings
        if not isinstance(settings, Mapping):
            raise RendererError(f"`settings`: expected StereoSettings or a mapping of its fields, got "
                                f"{type(settings).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(settings) - known)
        if unknown:
            raise RendererError(f"`settings`: unknown key(s) {unknown}; known: {', '.join(sorted(known))}")
        kw = dict(settings)
        if kw.get("split_by", "pair") is None:
            kw["split_by"] = "pair"
        return cls(**kw)

    def with_variant(self, variant: str | None, worker_variant: str | None) -> StereoSettings:
        """These settings with the variant to record and the one workers set (checked again)."""
        return replace(self, variant=variant, worker_variant=worker_variant)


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


def mixed_pencil_twist(view: dict, dist: float, fov: float, width: int, height: int, baseline: float) -> float:
    """The twist (per scene unit) of a pencil camera in a mixed rectified pair: the larger of ``cameras.look_at``'s
    (``view["twist"]``, else ``3 / extent``) and ``2 V / baseline``, ``V`` the vertical field of view (radians).

    In each plane through a pencil's axis its rays meet at one point of the axis, and with twist ``k`` that point
    moves along the axis by ``V / k`` over the image's rows. Beside a camera whose rays of that plane meet at a
    fixed point (a pinhole's centre, a two-slit's slit), the pair's baseline in a row is ``baseline`` plus that
    offset: with look_at's twist the offset exceeds the baseline (the effective baseline changes sign down the
    image and no baseline sets the disparity range); with ``2 V / baseline`` it changes by about half the
    baseline over the image (about a quarter either way from the centre row's)."""
    extent = view.get("extent") or 2.0 * np.tan(np.radians(fov) / 2) * dist
    base = view.get("twist") or 3.0 / extent
    V = 2.0 * np.arctan(np.tan(np.radians(fov) / 2) * height / width)
    return float(max(base, 2.0 * V / abs(baseline)))


def pair_cameras(scene: str | SceneSource, kinds: tuple[str, str], width: int, height: int,
                 rng: np.random.Generator, *,
                 baseline: tuple[float, float] = DEFAULT_BASELINE, baseline_in: str = "depth",
                 viewpoints: str = "default", rectified: bool = False, with_rectification: bool = False,
                 slit_ratio: float | None = None) -> tuple[LinearCamera, LinearCamera, np.ndarray]:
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
    (``stereo_partner(..., partner=)``); oblique pairs (``rectified``, both oblique) are Pajdla's pair at view 0's
    orthographic camera, the drawn baseline setting the disparity range a pinhole pair of that baseline would have
    at this view (:func:`~renderer.products.stereo.resampled.oblique_draw`: a fifth item,
    the plan, with ``with_rectification``; its depths are nominal until fitted to the loaded scene).

    ``slit_ratio`` overrides the scene's ratio of a two-slit camera's slit distances (``cameras.look_at``'s, 2.5 by
    default): a mixed rectified pair's row scale changes with depth by the step between its two slits.

    Returns (camera 0, camera 1, T) with ``T`` mapping camera 0's frame to camera 1's (``X1 = T X0``), and with
    ``with_rectification`` (and ``rectified``) a fourth item, the pair's ``cameras.epipolar.RectifiedPair``.
    """
    from scipy.spatial.transform import Rotation  # heavy: SciPy loads only when a pair is planned

    scene = resolve_scene(scene)
    sc = scene.viewpoint()  # a standard scene, or an XML file's sensor view (target at its median depth)
    eye, target = _viewpoint(sc, rng, viewpoints)
    dist = np.linalg.norm(target - eye)
    view = dict(sc.view)
    if slit_ratio is not None:  # a two-slit camera's second slit nearer its first (mixed rectified pairs)
        view["slit_ratio"] = float(slit_ratio)
    look_at = scene.look_at  # in the scene's units (a file's: a quarter of |target - eye|, as the standard scenes')
    cam0 = look_at(kinds[0], eye, target, sc.up, fov=sc.fov, width=width, height=height, **view)
    base_dir = rng.normal(size=3)
    base_dir[2] *= 0.2
    base_dir /= np.linalg.norm(base_dir)
    b = rng.uniform(*baseline) * (dist if baseline_in == "depth" else 1.0)
    rot = Rotation.from_rotvec(rng.uniform(-1, 1, 3) * np.radians(3.0)).as_matrix()
    Wm = np.eye(4)
    if rectified:
        if kinds[0] == kinds[1] and kinds[0] in RESAMPLED_KINDS:  # resampled: planned from view 0's orthographic
            ortho = look_at("orthographic", eye, target, sc.up, fov=sc.fov, width=width, height=height, **view)
            frac = float(b / dist)  # nominal disparity range (a fraction of the width) until fitted to the scene
            pin = look_at("pinhole", eye, target, sc.up, fov=sc.fov, width=width, height=height, **view)
            draw = oblique_draw(ObliquePlan(ortho, frac, near=0.5 * dist, plane=2.0 * dist,  # depths nominal: fitted
                                            pinhole=pin, baseline=float(b)))  # to the loaded scene
            return draw if with_rectification else draw[:3]  # (resampled.fitted_to_scene)
        if cam0.type != "pinhole" or kinds[1] != kinds[0]:  # mixed pairs: view 1 placed like view 0, then moved
            if kinds[0] != kinds[1] and "pencil" in kinds:  # the pencil's in-plane centres within half the baseline
                view["twist"] = mixed_pencil_twist(view, dist, sc.fov, width, height, b)
                if kinds[0] == "pencil":
                    cam0 = look_at(kinds[0], eye, target, sc.up, fov=sc.fov, width=width, height=height, **view)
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


def check_scenes(settings: StereoSettings) -> None:
    """Refuse, before anything is written, an XML scene that Mitsuba cannot load or whose sensor no linear
    camera can match (each pair would fail the same way), and ``viewpoints="random"`` on an XML scene (it has
    no eye region). Needs a Mitsuba variant set.

    Raises
    ------
    RendererError
        Naming the scene and the reason.
    """
    for s in settings.scenes:
        scene = resolve_scene(s)
        if settings.viewpoints == "random" and scene.viewpoint().eye_region is None:
            raise RendererError(f"`viewpoints`: 'random' needs a scene with an eye region (the standard scenes); "
                                f"the XML scene {s!r} has none: use viewpoints='default'")
        k0, k1 = settings.pair_kinds[0]
        pair_cameras(scene, (k0, k1), settings.width, settings.height, np.random.default_rng(0),
                     baseline=settings.baseline, baseline_in=settings.baseline_in, rectified=settings.rectified)


def pair_plan(settings: StereoSettings | Mapping[str, Any], i: int) -> dict[str, Any]:
    """The manifest entry of pair ``i`` (id, scene, kinds, seed, split) before it is made.

    Kinds cycle through ``kind_pairs`` (default: every ordered pair of ``kinds``), or are drawn from them
    with ``kind_sampling="random"``; scenes cycle through ``scenes``, shifted by one after each full cycle of
    kind pairs so that every kind pair meets every scene, and ``random`` becomes the random scene of a seed
    drawn for the pair (``random:SEED``). With ``split = (train, val, test)`` fractions each pair
    is drawn into one split. Every draw uses its own RNG seeded by ``(seed, i, k)``. ``settings`` may be a
    mapping of :class:`StereoSettings`' fields.
    """
    settings = StereoSettings.of(settings)
    seed = settings.seed
    kp = settings.pair_kinds
    if settings.kind_sampling == "random":
        k0, k1 = kp[int(np.random.default_rng([seed, i, 3]).integers(len(kp)))]
    else:
        k0, k1 = kp[i % len(kp)]
    # scenes cycle with a shift of one per full cycle of kind pairs, so that every kind pair meets every
    # scene (plain i % len(scenes) ties a kind pair to one scene when len(scenes) divides len(kind pairs)) and
    # every scene comes in turn (format 2's (i + i // K) % S stepped by two with one kind pair: every other scene)
    scene = settings.scenes[(i % len(kp) + i // len(kp)) % len(settings.scenes)]
    if scene == "random":
        scene = f"random:{int(np.random.default_rng([seed, i, 4]).integers(2**31 - 1))}"
    entry = {"id": f"pair_{i:04d}", "scene": scene, "kinds": [k0, k1], "seed": [seed, i]}
    if settings.split:
        if settings.split_by == "scene":
            entry["split"] = scene_split(settings, scene)
        else:
            u = np.random.default_rng([seed, i, 2]).random()
            entry["split"] = SPLITS[int(np.searchsorted(np.cumsum(settings.split), u, side="right").clip(0, 2))]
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


def scene_split(settings: StereoSettings | Mapping[str, Any], scene: str) -> str:
    """The split of every pair of ``scene`` when a dataset is split by scene (``split_by="scene"``): no scene
    is in two splits, so a model is tested on scenes it never saw.

    The listed scenes (but ``random``) are shared out by the split fractions, each nonzero fraction getting at
    least one scene while there are enough, in an order drawn from the dataset's seed; each random scene
    (``random:SEED``, one per pair) is a scene of its own, drawn into a split by its seed.
    """
    settings = StereoSettings.of(settings)
    fractions, seed = settings.split, settings.seed
    listed = sorted({s for s in settings.scenes if s != "random"})
    if scene not in listed:  # random:SEED
        u = np.random.default_rng([seed, 5, zlib.crc32(scene.encode())]).random()
        return SPLITS[int(np.searchsorted(np.cumsum(fractions), u, side="right").clip(0, 2))]
    order = [listed[j] for j in np.random.default_rng([seed, 6]).permutation(len(listed))]
    bounds = np.cumsum(_apportion(fractions, len(listed)))
    return SPLITS[int(np.searchsorted(bounds, order.index(scene), side="right").clip(0, 2))]

"""Synthetic stereo datasets of linear cameras with exact ground truth (`lincam stereo`, `load`)."""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

import cameras
import scenes
from cameras import LinearCamera
from cameras.camfile import write_text_atomic
from cameras.epipolar import (
    algebraic_residuals,
    epipolar_curve,
    essential_matrix,
    fundamental_matrix,
    sampson_residuals,
)

from .errors import RendererError
from .imageio import read_exr, to_srgb8, write_exr, write_png

__all__ = ["FORMAT", "FORMAT_VERSION", "DEFAULT_SCENES", "generate", "generate_pair", "pair_plan", "load",
           "Dataset", "Pair", "pair_cameras", "ground_truth_matches"]

FORMAT = "lincam-stereo"
FORMAT_VERSION = 1
DEFAULT_SCENES = ("checker-room", "cornell-box", "street")


def pair_cameras(scene: str, kinds: tuple[str, str], width: int, height: int,
                 rng: np.random.Generator) -> tuple[LinearCamera, LinearCamera, np.ndarray]:
    """Two overlapping cameras of the given kinds at the scene's default viewpoint, and the relative pose.

    View 0 sits at the viewpoint with a small random turn; view 1 is view 0's local camera moved by a random
    rigid motion ``T`` (baseline 3-8 % of the viewing distance, turn up to 3 degrees towards the target).
    Returns (camera 0, camera 1, T) with ``T`` mapping camera 0's frame to camera 1's (``X1 = T X0``).
    """
    from scipy.spatial.transform import Rotation

    from .render import scene_viewpoint

    sc = scene_viewpoint(scene)  # a standard scene, or an XML file's sensor view (target at its median depth)
    eye, target = np.array(sc.eye, dtype=float), np.array(sc.target, dtype=float)
    dist = np.linalg.norm(target - eye)
    jitter = rng.uniform(-0.02, 0.02, 3) * dist
    view = dict(sc.view)
    from .xmlscene import is_xml_scene, look_at_units

    if is_xml_scene(scene):  # in the scene's units: a quarter of the viewing distance, as the standard scenes'
        def look_at(kind: str, *a: Any, **kw: Any) -> LinearCamera:
            return look_at_units(kind, *a, unit=dist / 4.0, **kw)
    else:
        look_at = cameras.look_at
    cam0 = look_at(kinds[0], eye + jitter, target, sc.up, fov=sc.fov, width=width, height=height, **view)
    base_dir = rng.normal(size=3)
    base_dir[2] *= 0.2
    base_dir /= np.linalg.norm(base_dir)
    baseline = rng.uniform(0.03, 0.08) * dist
    rot = Rotation.from_rotvec(rng.uniform(-1, 1, 3) * np.radians(3.0)).as_matrix()
    # camera 1 in world: its own kind's look-at camera, moved by the world motion W about the eye
    cam1_nominal = look_at(kinds[1], eye + jitter, target, sc.up, fov=sc.fov, width=width, height=height, **view)
    Wm = np.eye(4)
    Wm[:3, :3] = rot
    Wm[:3, 3] = (eye + jitter) - rot @ (eye + jitter) + baseline * base_dir
    cam1 = cam1_nominal.transformed(Wm)
    return cam0, cam1, np.linalg.inv(Wm)


def ground_truth_matches(scene_obj0: Any, scene_obj1: Any, cam0: LinearCamera, cam1: LinearCamera,
                         stride: int = 1) -> dict[str, np.ndarray]:
    """Exact correspondences with occlusion: every ``stride``-th pixel centre of view 0 whose hit point is
    seen by view 1 (view 1's own ray through its projection hits that same point first).

    ``points`` are the float32 hit points (in float64); ``px0``/``px1`` their float64 projections, so the
    stored values satisfy the epipolar constraints to rounding; ``mask`` (H, W) marks the pixels of view 0.
    """
    import mitsuba as mi

    from .check import cast_pixel_centres

    centres, pts, valid = cast_pixel_centres(scene_obj0, cam0)
    W, H = cam0.width, cam0.height
    sel = np.zeros(len(centres), dtype=bool)
    grid = np.zeros((H, W), dtype=bool)
    grid[::stride, ::stride] = True
    sel[grid.ravel()] = True
    ok = valid & sel
    p = pts[ok]
    px1 = cam1.project(p)
    inside = cam1.in_image(px1) & cam1.visible(p)
    # occlusion: cast view 1's ray through px1 and compare the hit point
    sensor = scene_obj1.sensors()[0]
    q = px1[inside]
    s2 = mi.Point2f(mi.Float((q[:, 0] / W).astype(np.float32)), mi.Float((q[:, 1] / H).astype(np.float32)))
    ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), s2, mi.Point2f(0.5, 0.5))
    si = scene_obj1.ray_intersect(ray)
    hit = np.array(si.p, dtype=np.float64).reshape(3, -1).T
    hv = np.array(si.is_valid(), dtype=bool)
    scale = np.maximum(np.linalg.norm(p[inside] - cam1.retina_points(q), axis=1), 1e-6)
    same = hv & (np.linalg.norm(hit - p[inside], axis=1) <= 1e-3 * scale + 1e-5)
    keep = np.zeros(len(p), dtype=bool)
    keep[np.flatnonzero(inside)[same]] = True
    points = p[keep]
    idx = np.flatnonzero(ok)[keep]
    mask = np.zeros(H * W, dtype=bool)
    mask[idx] = True
    return {"px0": cam0.project(points), "px1": cam1.project(points), "points": points,
            "mask": mask.reshape(H, W)}


def _epipolar_json(cam0: LinearCamera, cam1: LinearCamera, T: np.ndarray, m: dict[str, np.ndarray]) -> dict:
    F = fundamental_matrix(cam0, cam1)
    es = essential_matrix(cam0, cam1)
    out: dict[str, Any] = {"F": (F / np.linalg.norm(F)).tolist(), "E": (es.E / np.linalg.norm(es.E)).tolist(),
                           "K0": es.K0.tolist(), "K1": es.K1.tolist(), "M0": es.M0.tolist(), "M1": es.M1.tolist(),
                           "kinds": [cam0.kind, cam1.kind], "camera0_from_world": np.eye(4).tolist(),
                           "relative_pose": T.tolist(),
                           "note": "lift(u0) F lift(u1) = 0 for u = (px, py, 1); standard_lift(kind, K u) for E"}
    if len(m["px0"]):
        ra = algebraic_residuals(F, m["px0"], m["px1"])
        rs = sampson_residuals(F, m["px0"], m["px1"])
        a, b = es.lifts(m["px0"], m["px1"])
        re = np.abs(np.einsum("ni,ij,nj->n", a, es.E, b)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(es.E)
                                                            * np.linalg.norm(b, axis=1))
        out["residuals"] = {"F_algebraic_max": float(ra.max()), "F_algebraic_median": float(np.median(ra)),
                            "F_sampson_px_max": float(rs.max()), "E_algebraic_max": float(re.max()),
                            "matches": int(len(ra))}
    return out


def _draw_polyline(img: np.ndarray, pts: np.ndarray, color: tuple[int, int, int]) -> None:
    H, W = img.shape[:2]
    for a, b in zip(pts[:-1], pts[1:]):
        n = int(np.ceil(np.linalg.norm(b - a) * 2)) + 1
        for t in np.linspace(0, 1, n):
            x, y = a + t * (b - a)
            i, j = int(x), int(y)
            if 0 <= i < W and 0 <= j < H:
                img[j, i] = color


def _draw_cross(img: np.ndarray, p: np.ndarray, color: tuple[int, int, int], r: int | None = None) -> None:
    H, W = img.shape[:2]
    r = r if r is not None else max(3, W // 80)
    x, y = int(p[0]), int(p[1])
    for d in range(-r, r + 1):
        for i, j in ((x + d, y), (x, y + d)):
            if 0 <= i < W and 0 <= j < H:
                img[j, i] = color


def epipolar_picture(im0: np.ndarray, im1: np.ndarray, cam0: LinearCamera, cam1: LinearCamera, px0: np.ndarray,
                     px1: np.ndarray | None = None) -> np.ndarray:
    """Both images side by side (8-bit), a few pixels marked in view 0 and their epipolar curves in view 1."""
    a, b = to_srgb8(im0).copy(), to_srgb8(im1).copy()
    F = fundamental_matrix(cam0, cam1)
    colors = [(255, 64, 64), (64, 255, 64), (80, 160, 255), (255, 220, 0), (255, 0, 255), (0, 255, 255)]
    for k, p in enumerate(px0):
        c = colors[k % len(colors)]
        _draw_cross(a, p, c)
        for line in epipolar_curve(F, p, cam1.width, cam1.height):
            _draw_polyline(b, line, c)
        if px1 is not None:
            _draw_cross(b, px1[k], (255, 255, 255), max(2, cam1.width // 160))
    gap = np.full((a.shape[0], 4, 3), 32, dtype=np.uint8)
    return np.concatenate([a, gap, b], axis=1)


@dataclass
class Pair:
    """One stereo pair of a dataset (files loaded lazily)."""

    path: Path
    info: dict[str, Any]

    @cached_property
    def cameras(self) -> tuple[LinearCamera, LinearCamera]:
        return cameras.load_camera(self.path / "cam0.json"), cameras.load_camera(self.path / "cam1.json")

    @cached_property
    def matches(self) -> dict[str, np.ndarray]:
        with np.load(self.path / "matches.npz") as z:
            return {k: z[k] for k in z.files}

    @cached_property
    def epipolar(self) -> dict[str, Any]:
        return json.loads((self.path / "epipolar.json").read_text())

    def view(self, i: int) -> dict[str, np.ndarray]:
        """Channels of ``im{i}.exr``: ``rgb`` (H, W, 3), ``depth`` (H, W), ``position`` (H, W, 3)."""
        ch, _ = read_exr(self.path / f"im{i}.exr")
        return {"rgb": np.stack([ch[c] for c in "RGB"], axis=2), "depth": ch["depth.Z"],
                "position": np.stack([ch[f"position.{c}"] for c in "XYZ"], axis=2)}


@dataclass
class Dataset:
    """A loaded dataset: its manifest and pairs."""

    path: Path
    manifest: dict[str, Any]

    @property
    def pairs(self) -> list[Pair]:
        return [Pair(self.path / p["id"], p) for p in self.manifest["pairs"] if (self.path / p["id"]).is_dir()]

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, i: int) -> Pair:
        return self.pairs[i]


def load(path: str | os.PathLike) -> Dataset:
    """Open a dataset folder written by :func:`generate` (checks the format and version)."""
    p = Path(path)
    try:
        manifest = json.loads((p / "dataset.json").read_text())
    except OSError:
        raise RendererError(f"{p}: not a lincam stereo dataset (no readable dataset.json)") from None
    if manifest.get("format") != FORMAT:
        raise RendererError(f"{p}/dataset.json: format {manifest.get('format')!r}, expected {FORMAT!r}")
    if int(manifest.get("version", 0)) > FORMAT_VERSION:
        raise RendererError(f"{p}/dataset.json: format version {manifest['version']} is newer than this lincam "
                            f"reads ({FORMAT_VERSION})")
    return Dataset(p, manifest)


def _kind_pairs(kinds: Sequence[str]) -> list[tuple[str, str]]:
    return list(product(kinds, kinds))


def pair_plan(settings: dict[str, Any], i: int) -> dict[str, Any]:
    """The manifest entry of pair ``i`` (id, scene, kinds, seed) before it is made."""
    kp = _kind_pairs(settings["kinds"])
    k0, k1 = kp[i % len(kp)]
    return {"id": f"pair_{i:04d}", "scene": settings["scenes"][i % len(settings["scenes"])], "kinds": [k0, k1],
            "seed": [settings["seed"], i]}


def generate_pair(out: str | os.PathLike, i: int, settings: dict[str, Any]) -> dict[str, Any]:
    """Render pair ``i`` of a dataset into a temporary folder and rename it into place (one task).

    Everything random comes from ``default_rng([seed, i])``, so the result does not depend on which
    process or machine runs it. Returns the manifest entry (with ``matches`` and ``seconds``); a pair
    folder that already exists is left alone (``skipped``).
    """
    import mitsuba as mi

    from .render import film_channels, load_scene
    from .variants import set_variant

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
    cam0, cam1, T = pair_cameras(scene, (k0, k1), width, height, rng)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{pid}-", dir=outp))
    try:
        scene_objs, rgbs = [], []
        for view, cam in enumerate((cam0, cam1)):
            render_seed = int(rng.integers(0, 2**31 - 1))
            sc = load_scene(scene, cam, spp=spp, seed=render_seed, aovs=("depth", "position"))
            mi.render(sc, spp=spp, seed=render_seed)
            ch = film_channels(sc.sensors()[0].film())
            write_exr(tmp / f"im{view}.exr", {"rgb": ch["rgb"], "depth": ch["depth"], "position": ch["position"]},
                      {"camera": json.dumps(cam.to_dict()), "settings": json.dumps({"spp": spp,
                                                                                    "seed": render_seed})})
            write_png(tmp / f"im{view}.png", ch["rgb"])
            cam.save(tmp / f"cam{view}.json")
            scene_objs.append(sc)  # the same camera and geometry serve the exact match casting
            rgbs.append(ch["rgb"])
        m = ground_truth_matches(scene_objs[0], scene_objs[1], cam0, cam1, stride)
        write_png(tmp / "mask0nocc.png", np.repeat((m["mask"] * 255).astype(np.uint8)[:, :, None], 3, axis=2),
                  linear=False)
        np.savez_compressed(tmp / "matches.npz", px0=m["px0"], px1=m["px1"], points=m["points"])
        ep = _epipolar_json(cam0, cam1, T, m)
        write_text_atomic(tmp / "epipolar.json", json.dumps(ep, indent=1) + "\n")
        if len(m["px0"]):
            pick = np.random.default_rng([seed, i, 1]).choice(len(m["px0"]), min(6, len(m["px0"])), replace=False)
            pic = epipolar_picture(rgbs[0], rgbs[1], cam0, cam1, m["px0"][pick], m["px1"][pick])
            write_png(tmp / "epipolar.png", pic, linear=False)
        if final.is_dir():  # another worker finished the same pair meanwhile (a retried task)
            shutil.rmtree(tmp, ignore_errors=True)
            return dict(entry, skipped=True)
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    res = ep.get("residuals", {})
    return dict(entry, matches=int(len(m["px0"])), seconds=round(time.perf_counter() - t0, 3),
                F_residual=res.get("F_algebraic_max"))


def generate(out: str | os.PathLike, *, pairs: int = 4, kinds: Sequence[str] | None = None,
             scene_names: Sequence[str] | None = None, width: int = 320, height: int = 240, spp: int = 64,
             seed: int = 0, stride: int = 1, command: str | None = None, stream: Any = None,
             variant: str | None = None, executor: str | None = None, address: str | None = None,
             workers: int | None = None, gpus_per_task: float = 0.0) -> Dataset:
    """Write (or complete) a dataset of ``pairs`` stereo pairs under ``out``; see docs/stereo-format.md.

    Pair ``i`` uses the RNG seeded by ``(seed, i)``; its kinds cycle through all ordered pairs of ``kinds``
    and its scene through ``scene_names``. A finished pair folder is skipped on a rerun; each pair is
    written into a temporary folder and renamed into place, and ``dataset.json`` is rewritten atomically
    after each pair, so an interrupted run leaves no half pair. ``executor="ray"`` runs one Ray task per
    pair (see :mod:`renderer.distributed`); otherwise the pairs are made in this process.
    """
    from .variants import set_variant

    stream = stream or sys.stdout
    kinds = list(kinds or cameras.VIEW_KINDS)
    bad = [k for k in kinds if k not in cameras.VIEW_KINDS]
    if bad:
        raise RendererError(f"`kinds`: unknown kind {bad[0]!r}; valid: {', '.join(cameras.VIEW_KINDS)}")
    scene_names = list(scene_names or DEFAULT_SCENES)
    bad = [s for s in scene_names if s not in scenes.SCENES and not Path(s).is_file()]
    if bad:
        raise RendererError(f"`scenes`: unknown scene {bad[0]!r}: not a standard scene ({', '.join(scenes.SCENES)}) "
                            "and not a Mitsuba XML file")
    scene_names = [s if s in scenes.SCENES else str(Path(s).resolve()) for s in scene_names]
    if pairs <= 0:
        raise RendererError(f"`pairs`: expected a positive number, got {pairs}")
    if executor not in (None, "ray"):
        raise RendererError(f"`executor`: expected 'ray' (or none for this process), got {executor!r}")
    v = set_variant(variant) if executor is None else (variant or "per-worker")
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    for leftover in outp.glob(".tmp-*"):  # an interrupted earlier run
        shutil.rmtree(leftover, ignore_errors=True)
    settings = {"pairs": pairs, "kinds": kinds, "scenes": scene_names, "width": width, "height": height, "spp": spp,
                "seed": seed, "stride": stride, "variant": v}
    mpath = outp / "dataset.json"
    entries: dict[str, dict] = {}
    if mpath.exists():
        old = json.loads(mpath.read_text())
        entries = {p["id"]: p for p in old.get("pairs", []) if (outp / p["id"]).is_dir()}
        prev = {k: old.get("settings", {}).get(k) for k in ("kinds", "scenes", "width", "height", "spp", "seed",
                                                           "stride")}
        now = {k: settings[k] for k in prev}
        if prev != now:
            raise RendererError(f"{outp}: an existing dataset with other settings ({prev}); use a new --out")
    manifest = {"format": FORMAT, "version": FORMAT_VERSION, "generator": command or "renderer.stereo.generate",
                "lincam_version": cameras.__version__, "settings": settings, "pairs": []}

    def write_manifest() -> None:
        manifest["pairs"] = [entries[k] for k in sorted(entries)]
        write_text_atomic(mpath, json.dumps(manifest, indent=1) + "\n")

    todo = []
    for i in range(pairs):
        e = pair_plan(settings, i)
        if (outp / e["id"]).is_dir():
            entries.setdefault(e["id"], e)
            print(f"[{i + 1}/{pairs}] {e['id']} exists, skipped", file=stream, flush=True)
        else:
            todo.append(i)
    t_start = time.perf_counter()
    done = 0
    worker_settings = dict(settings, worker_variant=variant)
    if executor == "ray":
        from .distributed import run_tasks

        results = run_tasks(generate_pair, [(str(outp), i, worker_settings) for i in todo], address=address,
                            workers=workers, gpus_per_task=gpus_per_task, stream=stream)
    else:
        results = (generate_pair(outp, i, worker_settings) for i in todo)
    for entry in results:
        skipped = entry.pop("skipped", False)
        entries[entry["id"]] = {k: entry[k] for k in ("id", "scene", "kinds", "seed", "matches") if k in entry}
        write_manifest()
        done += not skipped
        i = int(entry["id"].split("_")[1])
        if not skipped:
            print(f"[{i + 1}/{pairs}] {entry['id']} {entry['scene']} {entry['kinds'][0]}/{entry['kinds'][1]}: "
                  f"{entry['matches']} matches, F residual {entry.get('F_residual') or float('nan'):.1e}, "
                  f"{entry['seconds']:.1f} s", file=stream, flush=True)
    write_manifest()
    for leftover in outp.glob(".tmp-*"):  # left by a worker that died mid-pair (its task was retried)
        shutil.rmtree(leftover, ignore_errors=True)
    total = time.perf_counter() - t_start
    if done:
        print(f"{done} pairs in {total:.1f} s ({60 * done / total:.1f} pairs/min)", file=stream)
    return load(outp)

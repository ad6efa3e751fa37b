"""Synthetic stereo datasets of linear cameras with exact ground truth (`lincam stereo`, `load`)."""

from __future__ import annotations

import errno
import json
import os
import shutil
import sys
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
from cameras.atomic import TMP_TAG, fsync_dir, is_stale_tmp, mkdir_mode, owner_tag, remove_stale_tmps
from cameras.camfile import read_data_file, write_text_atomic
from cameras.epipolar import (
    algebraic_residuals,
    epipolar_curve,
    essential_matrix,
    fundamental_matrix,
    sampson_residuals,
)

from .errors import DatasetBusyError, RendererError
from .imageio import read_exr, to_srgb8, write_exr, write_png

__all__ = ["FORMAT", "FORMAT_VERSION", "DEFAULT_SCENES", "generate", "generate_pair", "pair_plan", "load",
           "Dataset", "Pair", "pair_cameras", "ground_truth_matches", "pair_state", "DatasetLock", "LOCK_NAME",
           "COMPLETE_NAME", "PAIR_FILES"]

FORMAT = "lincam-stereo"
FORMAT_VERSION = 1
DEFAULT_SCENES = ("checker-room", "cornell-box", "street")
#: The writer's lock file in a dataset folder (holds the owner's pid, host, start time and command).
LOCK_NAME = "dataset.lock"
#: Written last into a pair's temporary folder, before the rename: its manifest entry, the settings that made
#: it and every file's size. A pair folder without it (or whose files disagree with it) is not complete.
COMPLETE_NAME = "complete.json"
#: The files of every pair (``epipolar.png`` too when the pair has matches).
PAIR_FILES = ("im0.exr", "im1.exr", "im0.png", "im1.png", "cam0.json", "cam1.json", "matches.npz",
              "epipolar.json", "mask0nocc.png")
#: The settings a rerun must repeat to extend or complete a dataset.
_SAME_SETTINGS = ("kinds", "scenes", "width", "height", "spp", "seed", "stride", "variant")


def pair_cameras(scene: str, kinds: tuple[str, str], width: int, height: int,
                 rng: np.random.Generator) -> tuple[LinearCamera, LinearCamera, np.ndarray]:
    """Two overlapping cameras of the given kinds at the scene's default viewpoint, and the relative pose.

    View 0 sits at the viewpoint with a small random turn; view 1 is view 0's local camera moved by a random
    rigid motion ``T`` (baseline 3-8 % of the viewing distance, turn up to 3 degrees towards the target).
    Returns (camera 0, camera 1, T) with ``T`` mapping camera 0's frame to camera 1's (``X1 = T X0``).
    """
    from scipy.spatial.transform import Rotation

    sc = scenes.get(scene)
    eye, target = np.array(sc.eye, dtype=float), np.array(sc.target, dtype=float)
    dist = np.linalg.norm(target - eye)
    jitter = rng.uniform(-0.02, 0.02, 3) * dist
    view = dict(sc.view)
    cam0 = cameras.look_at(kinds[0], eye + jitter, target, sc.up, fov=sc.fov, width=width, height=height, **view)
    base_dir = rng.normal(size=3)
    base_dir[2] *= 0.2
    base_dir /= np.linalg.norm(base_dir)
    baseline = rng.uniform(0.03, 0.08) * dist
    rot = Rotation.from_rotvec(rng.uniform(-1, 1, 3) * np.radians(3.0)).as_matrix()
    # camera 1 in world: its own kind's look-at camera, moved by the world motion W about the eye
    cam1_nominal = cameras.look_at(kinds[1], eye + jitter, target, sc.up, fov=sc.fov, width=width, height=height,
                                   **view)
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
    if len(q) == 0:  # nothing of view 0's sampled pixels is in view 1's image (Dr.Jit wants non-empty arrays)
        empty = np.zeros((0, 2))
        return {"px0": empty, "px1": empty.copy(), "points": np.zeros((0, 3)), "mask": np.zeros((H, W), bool)}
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
        return [Pair(self.path / p["id"], p) for p in self.manifest["pairs"]
                if pair_state(self.path / p["id"])[0] in ("complete", "legacy")]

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
    files = {}
    for name in need:
        try:
            files[name] = (tmp / name).stat().st_size
        except OSError:
            files[name] = 0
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
    if not f.is_dir():
        return "absent", None
    marker = f / COMPLETE_NAME
    if marker.is_file():
        try:
            rec = json.loads(marker.read_text())
            files = rec["files"]
            wrong = [n for n, size in files.items() if not (f / n).is_file() or (f / n).stat().st_size != size]
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return "incomplete", f"unreadable {COMPLETE_NAME}"
        if wrong:
            return "incomplete", f"missing or changed: {', '.join(sorted(wrong))}"
        return "complete", rec
    missing = [n for n in PAIR_FILES if not (f / n).is_file() or (f / n).stat().st_size == 0]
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
        import fcntl
        import socket

        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as e:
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
    tmp = _pair_tmpdir(outp, pid)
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
        if not _finalize_pair(tmp, final, dict(entry, matches=int(len(m["px0"]))), settings):
            return dict(entry, skipped=True)  # another worker finished the same pair meanwhile (a retried task)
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
    written into a temporary folder, given a complete-marker (``complete.json``) and renamed into place, and
    ``dataset.json`` is rebuilt from the complete pair folders and rewritten atomically after each pair, so an
    interrupted run leaves no half pair. One writer at a time: the run holds :class:`DatasetLock` (a second
    run on the same folder gets :class:`~renderer.errors.DatasetBusyError`; a killed run's lock is released by
    the kernel). Other settings, or fewer ``pairs`` than the dataset has, are refused. ``executor="ray"``
    runs one Ray task per pair (see :mod:`renderer.distributed`); otherwise the pairs are made in this process.
    """
    from .variants import set_variant

    stream = stream or sys.stdout
    kinds = list(kinds or cameras.VIEW_KINDS)
    bad = [k for k in kinds if k not in cameras.VIEW_KINDS]
    if bad:
        raise RendererError(f"`kinds`: unknown kind {bad[0]!r}; valid: {', '.join(cameras.VIEW_KINDS)}")
    scene_names = list(scene_names or DEFAULT_SCENES)
    bad = [s for s in scene_names if s not in scenes.SCENES]
    if bad:
        raise RendererError(f"`scenes`: unknown scene {bad[0]!r}; standard scenes: {', '.join(scenes.SCENES)}")
    if pairs <= 0:
        raise RendererError(f"`pairs`: expected a positive number, got {pairs}")
    if executor not in (None, "ray"):
        raise RendererError(f"`executor`: expected 'ray' (or none for this process), got {executor!r}")
    from .limits import check_render_size, check_seed

    check_seed(seed, "`seed`")
    check_render_size(width, height, spp, what="stereo view")
    if not isinstance(stride, int) or not 1 <= stride <= min(width, height):
        raise RendererError(f"`stride`: expected an integer in [1, {min(width, height)}] (at most the image's "
                            f"smaller side, {width}x{height}), got {stride!r}")
    v = set_variant(variant) if executor is None else (variant or "per-worker")
    outp = Path(out)
    mkdir_mode(outp)
    settings = {"pairs": pairs, "kinds": kinds, "scenes": scene_names, "width": width, "height": height, "spp": spp,
                "seed": seed, "stride": stride, "variant": v}
    with DatasetLock(outp, command or "renderer.stereo.generate"):
        _remove_leftovers(outp)
        entries = _resume(outp, settings, stream)
        manifest = {"format": FORMAT, "version": FORMAT_VERSION, "generator": command or "renderer.stereo.generate",
                    "lincam_version": cameras.__version__, "settings": settings, "pairs": []}
        mpath = outp / "dataset.json"

        def write_manifest() -> None:
            manifest["pairs"] = [entries[k] for k in sorted(entries)]
            write_text_atomic(mpath, json.dumps(manifest, indent=1) + "\n")

        todo = []
        for i in range(pairs):
            e = pair_plan(settings, i)
            if e["id"] in entries:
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
        try:
            for entry in results:
                skipped = entry.pop("skipped", False)
                if skipped:  # finished by another worker: take its record
                    state, rec = pair_state(outp / entry["id"])
                    if state == "complete":
                        entry = dict(rec["entry"])
                entries[entry["id"]] = {k: entry[k] for k in ("id", "scene", "kinds", "seed", "matches")
                                        if k in entry}
                write_manifest()
                done += not skipped
                i = int(entry["id"].split("_")[1])
                if not skipped:
                    print(f"[{i + 1}/{pairs}] {entry['id']} {entry['scene']} {entry['kinds'][0]}/"
                          f"{entry['kinds'][1]}: {entry['matches']} matches, F residual "
                          f"{entry.get('F_residual') or float('nan'):.1e}, {entry['seconds']:.1f} s", file=stream,
                          flush=True)
        except BaseException:
            try:  # keep the manifest of the pairs made so far (it can be rebuilt from the folders anyway)
                write_manifest()
            except OSError:
                pass
            raise
        write_manifest()
        _remove_leftovers(outp)  # left by a worker that died mid-pair (its task was retried)
    total = time.perf_counter() - t_start
    if done:
        print(f"{done} pairs in {total:.1f} s ({60 * done / total:.1f} pairs/min)", file=stream)
    return load(outp)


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
        prev = {k: old["settings"].get(k) for k in _SAME_SETTINGS}
        if prev != now:
            diff = {k: prev[k] for k in _SAME_SETTINGS if prev[k] != now[k]}
            raise RendererError(f"{outp}: an existing dataset with other settings ({diff}, now "
                                f"{ {k: now[k] for k in diff} }); use a new --out")
        old_entries = {p["id"]: p for p in old.get("pairs", []) if isinstance(p, dict) and "id" in p}
    entries: dict[str, dict] = {}
    ids = set()
    for f in sorted(outp.glob("pair_*")):
        if not f.is_dir() or not f.name[5:].isdigit():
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
            entries[f.name] = dict(info["entry"])
        else:  # legacy: complete files, no marker (an older lincam); take the entry from the manifest
            i = int(f.name[5:])
            e = old_entries.get(f.name) or pair_plan(settings, i)
            if "matches" not in e:
                with np.load(f / "matches.npz") as z:
                    e = dict(e, matches=int(len(z["px0"])))
            entries[f.name] = e
        ids.add(int(f.name[5:]))
    if ids and max(ids) >= settings["pairs"]:
        raise RendererError(f"{outp}: the dataset has {max(ids) + 1} pairs, more than --pairs {settings['pairs']}; "
                            f"pass --pairs {max(ids) + 1} or more, or use a new --out")
    return entries

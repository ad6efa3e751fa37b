"""`lincam panorama`, `lincam mosaic` and `lincam gallery`: the multiperspective pictures."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import scenes

from ...errors import RendererError
from ...pipeline.check import cast_pixel_centres
from ...pipeline.imageio import write_exr, write_png
from ...pipeline.limits import check_out_folder
from ...pipeline.progress import Progress
from ...pipeline.render import default_camera, film_channels, render
from ...pipeline.scene import SceneSource, resolve_scene
from ...plugins.sensors.mosaic import Mosaic, mosaic_sensor_dict
from ...plugins.sensors.ods import ods_project, ods_sensor_dict
from .contact import contact_sheet
from .mosaic import preset
from .panorama import PanoramaSpec, render_panorama

__all__ = ["render_mosaic", "mosaic_frames", "ods_pair", "make_gallery"]


def _load_with_sensor(scene: str | SceneSource, sensor: dict[str, Any], spp: int, seed: int) -> Any:
    """The scene with ``sensor`` as its only sensor (:meth:`~renderer.pipeline.scene.SceneSource.load_sensor`: an
    XML scene keeps its integrator and its sensor's film type, filter and sampler type)."""
    return resolve_scene(scene).load_sensor(sensor, spp=spp, seed=seed)


def render_mosaic(scene: str | SceneSource, m: Mosaic, *, spp: int = 64, seed: int = 0) -> np.ndarray:
    """One render of a whole mosaic through the ``glc_mosaic`` sensor."""
    sc = _load_with_sensor(scene, mosaic_sensor_dict(m, spp=spp, seed=seed), spp, seed)
    mi.render(sc, spp=spp, seed=seed)
    return film_channels(sc.sensors()[0].film())["rgb"]


def mosaic_frames(scene: str | SceneSource, out: Path, frames: int, width: int, height: int, *, spp: int,
                  strength: float, seed: int, grid: tuple[int, int], stream: Any = None) -> list[Path]:
    """Faux-animation: ``frames`` numbered PNGs whose ray field turns smoothly, and an MP4 when ffmpeg exists.

    ``out`` is a folder (``out/frame_0000.png``, ..., ``out/animation.mp4``) or a ``.png`` file name
    (``x.png`` -> ``x_000.png``, ``x_001.png``, ... and ``x.mp4``; as many digits as the frame count needs,
    at least 3).
    """
    stream = stream or sys.stdout
    scene = resolve_scene(scene)
    sc = scene.viewpoint()

    out = Path(out)
    if out.suffix.lower() == ".png":
        digits = max(3, len(str(frames - 1)))
        out.parent.mkdir(parents=True, exist_ok=True)

        def frame_path(f: int) -> Path:
            return out.with_name(f"{out.stem}_{f:0{digits}d}.png")

        pattern, video = str(out.with_name(f"{out.stem}_%0{digits}d.png")), out.with_suffix(".mp4")
    else:
        out.mkdir(parents=True, exist_ok=True)

        def frame_path(f: int) -> Path:
            return out / f"frame_{f:04d}.png"

        pattern, video = str(out / "frame_%04d.png"), out / "animation.mp4"
    paths = []
    with Progress(frames, "frames", records=False) as bar:
        for f in range(frames):
            m = preset("faux-animation", width, height, grid=grid, strength=strength, seed=seed, t=f / frames,
                       eye=sc.eye, target=sc.target, fov=sc.fov)
            img = render_mosaic(scene, m, spp=spp, seed=f)
            p = frame_path(f)
            write_png(p, img)
            paths.append(p)
            bar.update()
            bar.write(f"{bar.tag()} {p}", file=stream)
    if shutil.which("ffmpeg"):
        subprocess.run(["ffmpeg", "-y", "-loglevel", "error", "-framerate", "12", "-i", pattern,
                        "-pix_fmt", "yuv420p", str(video)], check=False)
        if video.exists():
            paths.append(video)
            print(f"video: {video}", file=stream)
    else:
        print("no ffmpeg on PATH: frames only (install ffmpeg for animation.mp4)", file=stream)
    return paths


def ods_pair(scene: str | SceneSource, width: int, height: int, radius: float, *, centre: tuple,
             spp: int) -> dict[str, Any]:
    """Left and right ODS panoramas (one render each) and the measured vertical disparity."""
    scene = resolve_scene(scene)
    out: dict[str, Any] = {}
    for eye in ("left", "right"):
        sc = _load_with_sensor(scene, ods_sensor_dict(width, height, radius, eye, centre=centre, spp=spp), spp, 0)
        mi.render(sc, spp=spp)
        out[eye] = film_channels(sc.sensors()[0].film())["rgb"]
        c, pts, valid = cast_pixel_centres(sc, None)
        T = np.array(sc.sensors()[0].m_to_world.matrix, dtype=np.float64).reshape(4, 4)
        if not np.any(valid):
            raise RendererError(f"`radius` {radius:g}: no pixel centre of the {eye} panorama hits {scene.name!r} (a "
                                "viewing circle larger than the scene sees nothing); give a radius inside the scene")
        loc = (np.c_[pts, np.ones(len(pts))] @ np.linalg.inv(T).T)[:, :3][valid]
        own = ods_project(loc, width, height, radius, eye)
        other = ods_project(loc, width, height, radius, "right" if eye == "left" else "left")
        out[f"{eye}_reprojection_max_px"] = float(np.nanmax(np.abs(own - c[valid])))
        out[f"{eye}_vertical_disparity_max_px"] = float(np.nanmax(np.abs(own[:, 1] - other[:, 1])))
        out[f"{eye}_unseen_fraction"] = float(np.mean(np.isnan(other[:, 0])))
        del sc  # released before the other eye's scene is loaded (docs/kernel-reuse.md)
    return out


def make_gallery(out: Path = Path("outputs/gallery"), *, spp: int = 128, stream: Any = None) -> list[Path]:
    """The gallery: two-slit, pencil and oblique views of the checker room, a pushbroom street, a cubist
    Cornell box and a faux-animation strip; each as a PNG plus ``gallery.png`` (all of them)."""
    stream = stream or sys.stdout
    out = check_out_folder(out, "--out")
    t0 = time.perf_counter()
    items: list[tuple[str, np.ndarray]] = []
    for kind in ("two-slit", "pencil", "oblique"):
        r = render("checker-room", default_camera("checker-room", kind, 320, 240), spp=spp, progress=False)
        items.append((f"checker-room-{kind}", r.rgb))
    pano = render_panorama("street", PanoramaSpec(), 1024, 160, spp=spp)
    items.append(("street-pushbroom", pano["rgb"]))
    xs = render_panorama("street", replace(PanoramaSpec(), slit_distance=8.0), 1024, 160, spp=spp)
    items.append(("street-crossed-slits", xs["rgb"]))
    sc = scenes.get("cornell-box")
    m = preset("cubist", 320, 240, strength=0.04, seed=3, eye=sc.eye, target=sc.target, fov=sc.fov)
    items.append(("cornell-box-cubist", render_mosaic("cornell-box", m, spp=spp)))
    frames = []
    for f in range(6):
        mf = preset("faux-animation", 160, 120, strength=0.04, seed=3, t=f / 6, eye=sc.eye, target=sc.target,
                    fov=sc.fov)
        frames.append(render_mosaic("cornell-box", mf, spp=max(16, spp // 2), seed=f))
    items.append(("cornell-box-faux-animation-strip", np.concatenate(frames, axis=1)))
    paths = []
    for name, img in items:
        p = out / f"{name}.png"
        write_png(p, img)
        paths.append(p)
        print(f"wrote {p}", file=stream)
    small = [items[i][1] for i in range(3)] + [items[5][1]]
    contact_sheet(out / "gallery.png", small, ["two-slit", "pencil", "oblique", "cubist mosaic"], columns=4)
    paths.append(out / "gallery.png")
    print(f"gallery: {out} ({time.perf_counter() - t0:.1f} s)", file=stream)
    return paths


def save_panorama(res: dict[str, Any], out: Path) -> list[Path]:
    """EXR (with the camera) and PNG of a panorama render."""
    written = []
    if out.suffix.lower() == ".exr":
        write_exr(out, {"rgb": res["rgb"]}, {"camera": json.dumps(res["camera"].to_dict())})
        written.append(out)
        out = out.with_suffix(".png")
    write_png(out, res["rgb"])
    written.append(out)
    return written


__all__ += ["save_panorama"]

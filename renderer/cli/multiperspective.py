"""``lincam panorama``, ``mosaic``, ``gallery`` and ``demo``: multiperspective pictures."""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

import scenes

from ..errors import UnknownSceneError
from ..pipeline.imageio import write_png
from ..pipeline.scene import resolve_scene
from ..pipeline.xmlscene import RETINA_DISTANCE
from ..plugins.sensors.mosaic import Mosaic
from ..plugins.variants import set_variant
from ..products.multiperspective.demo import run_demo
from ..products.multiperspective.gallery import make_gallery, mosaic_frames, ods_pair, render_mosaic, save_panorama
from ..products.multiperspective.mosaic import PRESETS, preset, tile_cameras
from ..products.multiperspective.panorama import PanoramaSpec, render_panorama
from .args import (
    CLIError,
)

__all__ = ["cmd_panorama", "cmd_mosaic", "cmd_gallery", "cmd_demo"]


def cmd_panorama(args: argparse.Namespace) -> int:
    set_variant(args.variant)
    out = Path(args.out)
    view = resolve_scene(args.scene, sensor_index=args.sensor_index).sensor_view
    spec = PanoramaSpec()
    vfov, depth, radius, centre = args.vfov or 60.0, args.depth or 7.0, args.radius or 0.032, args.centre
    if view is not None:  # the path runs along the scene's sensor's right vector, centred on its eye, in its units
        length = args.length or view.extent
        a, b = view.eye - 0.5 * length * view.right, view.eye + 0.5 * length * view.right
        spec = PanoramaSpec(start=tuple(a), end=tuple(b), look=tuple(view.forward), up=tuple(view.up),
                            retina_distance=RETINA_DISTANCE * view.depth[1])
        tx = math.tan(math.radians(view.fov) / 2)
        vfov = args.vfov or math.degrees(2 * math.atan(tx * view.height / view.width))
        depth = args.depth or view.depth[1]
        radius = args.radius or 0.0065 * view.depth[1]
        centre = centre or tuple(view.eye)
        if not args.stereo:
            print(f"path: {length:.6g} scene units along the view's right vector {np.round(view.right, 6).tolist()}, "
                  f"centred on the eye {np.round(view.eye, 6).tolist()}, looking along "
                  f"{np.round(view.forward, 6).tolist()}; vertical fov {vfov:.4g} deg")
    elif args.length is not None:
        raise CLIError("--length: only for XML scenes (give --start/--end for a standard scene)")
    if args.stereo:
        res = ods_pair(args.scene, args.width, args.height, radius, centre=centre or (0.0, 1.2, 2.0), spp=args.spp)
        left, right = out.with_name(out.stem + "_left.png"), out.with_name(out.stem + "_right.png")
        write_png(left, res["left"])
        write_png(right, res["right"])
        print(f"wrote {left}, {right}")
        # ODS is not a linear camera: its rays come from float32 trigonometry per column (measured 1-5e-3 px
        # between the closed form and the rendered rays), so it is held to 1e-2 px, as the ODS tests are
        tol = 1e-2
        for eye in ("left", "right"):
            rep, vd = res[eye + "_reprojection_max_px"], res[eye + "_vertical_disparity_max_px"]
            verdict = "ok" if max(rep, vd) <= tol else "FAIL"
            print(f"{eye}: {verdict}: reprojection max {rep:.2e} px, vertical disparity max {vd:.2e} px (tolerance "
                  f"{tol:g} px each); {res[eye + '_unseen_fraction']:.2%} of the hit points lie inside the viewing "
                  f"circle (radius {radius:g}): no ray of the other eye passes through them, so they have no stereo "
                  f"match")
        return 0
    for k in ("start", "end", "look", "up"):
        if getattr(args, k) is not None:
            spec = replace(spec, **{k: getattr(args, k)})
    spec = replace(spec, vfov=vfov, slit_distance=args.slit_distance)
    res = render_panorama(args.scene, spec, args.width, args.height, spp=args.spp, seed=args.seed,
                          method=args.method, strips=args.strips, depth=depth)
    paths = save_panorama(res, out)
    kind = "crossed-slits" if args.slit_distance else "pushbroom"
    print(f"wrote {', '.join(map(str, paths))} ({kind}, {args.method}, {res['seconds']:.2f} s)")
    empty = float(np.mean(np.all(np.asarray(res["rgb"]) <= 1e-6, axis=-1)))
    if empty > 0.5:
        print(f"lincam: warning: {empty:.0%} of the panorama is black (rays that hit nothing lit): the path "
              f"(--start/--end, --look, --up, --vfov) does not frame {args.scene!r}; give a path along it",
              file=sys.stderr)
    return 0


def cmd_mosaic(args: argparse.Namespace) -> int:
    set_variant(args.variant)
    out = Path(args.out)
    scene = resolve_scene(args.scene)
    try:
        scene.check()
    except UnknownSceneError:
        raise CLIError(f"--scene: unknown scene {args.scene!r}: not a standard scene ({', '.join(scenes.SCENES)}) "
                       "and not a Mitsuba XML file") from None
    sc = scene.viewpoint()  # a scene file: tiles around its sensor's view
    unit = scene.unit
    grid = (args.grid[0], args.grid[1])
    if args.mosaic == "faux-animation":
        if out.suffix and out.suffix.lower() != ".png" and not out.is_dir():
            raise CLIError(f"--out: faux-animation writes PNG frames: expected a folder or a name ending in .png "
                           f"(x.png -> x_000.png, ...), got {args.out!r}")
        mosaic_frames(scene, out, args.frames, args.width, args.height, spp=args.spp, strength=args.strength,
                      seed=args.seed, grid=grid)
        return 0
    if args.mosaic in PRESETS:
        m = preset(args.mosaic, args.width, args.height, grid=grid, strength=args.strength, seed=args.seed,
                   eye=sc.eye, target=sc.target, fov=sc.fov, unit=unit)
    else:
        m = Mosaic.load(args.mosaic)
    if args.save_mosaic:
        m.save(args.save_mosaic)
    kinds = Counter(k if k in ("pinhole", "orthographic", "two-slit", "pushbroom", "pencil", "oblique")
                    else "not a camera" for _, k in tile_cameras(m))
    img = render_mosaic(scene, m, spp=args.spp, seed=args.seed)
    write_png(out, img)
    print(f"wrote {out} ({m.grid[0]}x{m.grid[1]} cells, {2 * m.grid[0] * m.grid[1]} tiles: "
          + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) + ")")
    return 0


def cmd_gallery(args: argparse.Namespace) -> int:
    set_variant(args.variant)
    make_gallery(Path(args.out), spp=args.spp)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    return run_demo(out=Path(args.out), width=args.width, height=args.height, spp=args.spp,
                    scene_names=args.scenes, kinds=args.kinds, variant=args.variant)

"""``lincam render`` (plain or tiled) and ``lincam check``: one image, and its per-pixel proof."""

from __future__ import annotations

import argparse
import json
import time as _time
from pathlib import Path

import mitsuba as mi

import cameras

from ..pipeline.check import check_scene
from ..pipeline.imageio import read_header, write_png
from ..pipeline.render import (
    render,
    save_result,
)
from ..pipeline.scene import resolve_scene
from ..pipeline.tiles import render_tiled, tile_settings
from ..plugins.variants import set_variant
from .args import (
    CLIError,
    _camera_arg,
    _params,
)

__all__ = ["cmd_render", "cmd_check"]


def _render_overrides(args: argparse.Namespace) -> dict:
    """The integrator / filter / sampler overrides of `lincam render` as render() keyword arguments."""
    kw: dict = {}
    if args.integrator:
        kw["integrator"] = {"type": args.integrator}
        if args.max_depth is not None:
            kw["integrator"]["max_depth"] = args.max_depth
    elif args.max_depth is not None:
        raise CLIError("--max-depth: give it with --integrator (the scene's own integrator is kept otherwise)")
    if args.filter:
        kw["rfilter"] = {"type": args.filter}
    if getattr(args, "sampler", None):
        kw["sampler"] = args.sampler
    return kw


def cmd_render(args: argparse.Namespace) -> int:
    if Path(args.out).suffix.lower() not in (".exr", ".png"):  # refused before anything renders
        raise CLIError(f"--out: expected a file name ending in .exr or .png, got {args.out!r}")

    scene = resolve_scene(args.scene, sensor_index=args.sensor_index, params=_params(args))
    overrides = _render_overrides(args)
    spp = args.spp if args.spp is not None else scene.default_spp(64)  # None: the scene's own sample count
    cam = _camera_arg(args.camera, scene, args.width, args.height, spp=1 if args.tile else (spp or 1))
    if args.tile:
        if args.passes is not None:
            raise CLIError("--passes: a tiled render counts its tiles; give --passes or --tile, not both")
        if Path(args.out).suffix.lower() != ".exr":
            raise CLIError(f"--tile: the output must be an .exr (written tile by tile), got {args.out!r}")
        tile_settings(scene, rfilter=args.filter, sampler=args.sampler)  # refused before anything renders
        spp = scene.sample_count(spp)
        set_variant(args.variant)

        t0 = _time.perf_counter()
        img = render_tiled(scene, cam, args.out, tile=args.tile, spp=spp, seed=args.seed, keep=True,
                           integrator=overrides.get("integrator"), rfilter=args.filter, sampler=args.sampler,
                           progress=not args.quiet, aovs=tuple(args.aov))
        png = Path(args.out).with_suffix(".png")
        write_png(png, img)
        print(f"wrote {args.out}, {png}  ({cam.type}, {cam.width}x{cam.height}, {spp} spp, tiles of {args.tile}, "
              f"box filter, independent sampler, {_time.perf_counter() - t0:.2f} s)")
        return 0
    res = render(scene, cam, spp=spp, seed=args.seed, variant=args.variant, aovs=args.aov,
                 progress=not args.quiet, passes=args.passes, **overrides)
    paths = save_result(res, args.out)
    st = res.settings
    print(f"wrote {', '.join(map(str, paths))}  ({res.camera.type}, {cam.width}x{cam.height}, {st['spp']} spp, "
          f"{st['integrator']['type']}, {st['sampler']['type']} sampler, "
          f"{(st['film'].get('rfilter') or {'type': 'gaussian'})['type']} filter, {st['variant']}, "
          + (f"{st['passes']} sample passes, " if st.get("passes") else "") + f"{res.seconds:.2f} s)")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    set_variant(args.variant) if args.variant or mi.variant() is None else None
    scene = resolve_scene(args.scene, sensor_index=args.sensor_index, params=_params(args))
    cam = _camera_arg(args.camera, scene, args.width, args.height)
    sc, _ = scene.load(cam, spp=1)
    res = check_scene(sc, cam, args.tol)
    print(f"{args.scene} / {cam.type}: {res.row()}  (tolerance {args.tol:g} px)")
    return 0 if res.ok else 1


def cmd_info(args: argparse.Namespace) -> int:
    """What a render's header says: size, channels, the camera and the settings it was rendered with."""
    info, meta = read_header(args.image)
    camera = settings = None
    try:
        camera = json.loads(meta["camera"]) if "camera" in meta else None
        settings = json.loads(meta["settings"]) if "settings" in meta else None
    except ValueError:
        pass
    if args.json:
        print(json.dumps({"file": str(args.image), **info, "camera": camera, "settings": settings,
                          "other": {k: v for k, v in meta.items() if k not in ("camera", "settings")}}, indent=1))
        return 0
    print(f"{args.image}: {info['width']}x{info['height']} {info['format']}, channels {', '.join(info['channels'])}")
    if camera is None and settings is None:
        print("no lincam header (lincam:camera, lincam:settings): not written by lincam, or an 8-bit preview")
        return 0
    if isinstance(camera, dict):
        try:
            cam = cameras.camera_from_dict(camera)
            print(f"camera: {cam.type}, {cam.width}x{cam.height} (lincam:camera; `--json` prints it, a camera "
                  "file's content)")
        except Exception as e:  # noqa: BLE001 - a header is data: say what it holds, whatever it is
            print(f"camera: not a valid camera ({str(e)[:200]})")
    if isinstance(settings, dict):
        print("settings (lincam:settings):")
        for k, v in settings.items():
            print(f"  {k}: {json.dumps(v) if isinstance(v, (dict, list)) else v}")
    for k, v in meta.items():
        if k not in ("camera", "settings"):
            print(f"{k}: {v[:200]}")
    return 0


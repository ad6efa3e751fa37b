"""The ``lincam`` command line: demo, render, check, classify, camera, scenes."""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import sys
import time as _time
import warnings
from collections import Counter
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
import scenes
from cameras import CameraError
from cameras.atomic import os_reason
from cameras.camfile import read_data_file, write_text_atomic

from ..errors import ImageIOError, RendererError, UnknownSceneError, UnknownVariantError, WriteError
from ..pipeline.check import check_scene
from ..pipeline.imageio import write_png
from ..pipeline.limits import SEED_MAX, check_int, check_render_size
from ..pipeline.render import (
    DEFAULT_FILTER,
    DEFAULT_SAMPLER,
    SAMPLERS,
    default_camera,
    fit_size,
    load_scene,
    render,
    resolve_camera,
    save_result,
    scene_viewpoint,
)
from ..pipeline.tiles import render_tiled, tile_settings
from ..pipeline.xmlscene import FILTERS, RETINA_DISTANCE, camera_note, is_xml_scene, scene_settings, scene_view
from ..plugins import PropertyError
from ..plugins.sensors.mosaic import Mosaic
from ..plugins.variants import set_variant
from ..products.batch import run_batch
from ..products.multiperspective.demo import run_demo
from ..products.multiperspective.gallery import make_gallery, mosaic_frames, ods_pair, render_mosaic, save_panorama
from ..products.multiperspective.mosaic import PRESETS, preset, tile_cameras
from ..products.multiperspective.panorama import PanoramaSpec, render_panorama
from ..products.regression.compare import DEFAULT_ALPHA, DEFAULT_PSNR, DEFAULT_PSNR_8BIT, DEFAULT_REL_MSE, compare_files
from ..products.regression.suite import run_suite
from ..products.stereo.dataset import generate

__all__ = ["main", "build_parser"]

EXIT_FAILED = 1  # an output could not be written (full disk, read-only folder, ...), or a verdict "no"
EXIT_USAGE = 2  # bad input: invalid arguments or files; also every error of the verdict commands below
EXIT_INTERNAL = 70  # a bug in lincam (EX_SOFTWARE); LINCAM_DEBUG=1 shows the traceback
EXIT_INTERRUPTED = 130
#: Commands whose exit status 1 is a verdict (different, check failed): any error there exits 2.
VERDICT_COMMANDS = ("compare", "regress", "check")


class CLIError(Exception):
    """A user error the CLI reports in one line (exit status 2)."""


def _csv(text: str) -> tuple[str, ...]:
    return tuple(t.strip() for t in text.split(",") if t.strip())


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _kind_pairs(text: str) -> tuple[tuple[str, ...], ...]:
    pairs = tuple(tuple(k.strip() for k in t.split("/")) for t in text.split(",") if t.strip())
    if not pairs or any(len(p) != 2 or not all(p) for p in pairs):
        raise argparse.ArgumentTypeError(f"expected ordered pairs KIND/KIND, comma-separated (e.g. "
                                         f"two-slit/pencil,pinhole/pinhole), got {text!r}")
    return pairs


def _integer(lo: int, what: str):  # noqa: ANN202 - an argparse type factory
    """An argparse type: an integer >= ``lo``, the error saying ``expected {what}``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"expected {what}, got {v}")
        return v

    return parse


_positive = _integer(1, "a positive integer")
_nonneg = _integer(0, "an integer >= 0")


def _param(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (a $NAME of the XML scene), got {text!r}")
    return name.strip(), value


def _params(args: argparse.Namespace) -> dict[str, str] | None:
    return dict(args.param) if getattr(args, "param", None) else None


def _scene_args(sp: argparse.ArgumentParser) -> None:
    """--sensor-index and --param, for commands that take a Mitsuba XML scene."""
    sp.add_argument("--sensor-index", type=_nonneg, default=0, metavar="N",
                    help="XML scenes: which of the scene's sensors gives the view, film, filter and sampler "
                         "(default 0, as mi.render)")
    sp.add_argument("--param", "-D", type=_param, action="append", default=None, metavar="NAME=VALUE",
                    help="XML scenes: a $NAME substitution (as mi.load_file's keyword arguments); repeatable")


def _csv_nonempty(text: str) -> tuple[str, ...]:
    v = _csv(text)
    if not v:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return v


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, {SEED_MAX}], got {text!r}") from None
    if not 0 <= v <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, {SEED_MAX}], got {v}")
    return v


def _number(lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False, hi_open: bool = False,
            nonzero: bool = False):  # noqa: ANN202 - an argparse type factory
    """An argparse type: a finite float in the interval [lo, hi] (ends open when asked)."""
    lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
    what = f"a finite number in {lb}{lo:g}, {hi:g}{rb}" + (", not 0" if nonzero else "")

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if (not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi)
                or (nonzero and v == 0)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return parse


_UNIT = _number(0.0, 1.0, lo_open=True, hi_open=True)
_POSITIVE_NUMBER = _number(0.0, lo_open=True)
_NONNEGATIVE = _number(0.0)
_FINITE = _number()
_ANGLE = _number(0.0, 180.0, lo_open=True, hi_open=True)


def _camera_arg(value: str, scene: str | None, width: int | None, height: int | None, sensor_index: int = 0,
                params: dict | None = None, spp: int = 1) -> cameras.LinearCamera:
    """A camera file, or a camera kind name (placed at the standard scene's default viewpoint, or matched to
    an XML scene's sensor); its size is checked against memory before anything is rendered."""
    if width and height:
        check_render_size(width, height, spp, what="--width/--height")
    cam = resolve_camera(value, scene or "", width, height, sensor_index=sensor_index, params=params)
    check_render_size(cam.width, cam.height, spp, what=f"camera {value!r}")
    return cam


def cmd_classify(args: argparse.Namespace) -> int:
    vals = args.matrix
    if len(vals) == 1:
        p = Path(vals[0])
        if not p.exists():
            raise CLIError(f"MATRIX: expected 16 numbers or a file, got {vals[0]!r} (no such file)")
        if not p.is_file():
            raise CLIError(f"MATRIX: expected 16 numbers or a file, got {vals[0]!r} (not a regular file)")
        if p.suffix.lower() in (".json", ".toml"):
            d = read_data_file(p, "MATRIX file", CLIError)
            if not isinstance(d, dict) or "map" not in d:
                raise CLIError(f"{p}: expected a camera file with a `map` key")
            A = d["map"]
        else:
            try:
                A = p.read_bytes().decode("utf-8").replace(",", " ").split()
            except (OSError, UnicodeDecodeError) as e:
                raise CLIError(f"MATRIX file {str(p)!r}: cannot read it as text: {e}") from None
    else:
        A = vals
    try:
        A = np.asarray(A, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise CLIError(f"MATRIX: expected 16 numbers, got {' '.join(map(str, vals))[:80]!r}") from None
    if A.size != 16:
        raise CLIError(f"MATRIX: expected 16 numbers (a row-major 4x4), got {A.size}")
    if not np.all(np.isfinite(A)):
        raise CLIError("MATRIX: expected finite numbers, got " + ", ".join(str(x) for x in A.ravel()
                                                                       if not np.isfinite(x))[:80])
    if np.abs(A).max() > 1e150:
        raise CLIError(f"MATRIX: entries of magnitude up to {np.abs(A).max():.3g} overflow in the classification; "
                       "scale the matrix (a camera map is defined up to scale) below 1e150")
    c = cameras.classify(A.reshape(4, 4), rtol=args.rtol)
    ev = ", ".join(f"{e.real:.6g}" if abs(e.imag) < 1e-15 else f"{e.real:.6g}{e.imag:+.6g}i" for e in c.eigenvalues)
    if args.json:
        print(json.dumps({"kind": c.kind, "eigenvalues": [[e.real, e.imag] for e in c.eigenvalues],
                          "locus": c.locus.describe(), "reduced": c.reduced.tolist(), "basis": c.basis.tolist(),
                          "eigenspace_dims": list(c.eigenspace_dims)}, indent=2))
        return 0
    print(f"kind:          {c.kind}{'' if c.is_camera else ' (not a camera)'}")
    print(f"eigenvalues:   {ev}" + (f"  (eigenspace dims {c.eigenspace_dims})" if c.eigenspace_dims else ""))
    mp = c.minimal_polynomial
    print(f"minimal poly:  X^2 {mp.coefficients[1]:+.6g} X {mp.coefficients[0]:+.6g}")
    print(f"locus:         {c.locus.describe()}")
    red = np.array2string(c.reduced, precision=4, suppress_small=True)
    print("reduced form:  " + red.replace("\n", "\n" + " " * 15))
    return 0


def cmd_scenes(args: argparse.Namespace) -> int:
    for name, sc in scenes.SCENES.items():
        print(f"{name:14s} {sc.description}")
    return 0


def cmd_camera(args: argparse.Namespace) -> int:
    if is_xml_scene(args.scene):
        view = scene_view(args.scene, args.sensor_index)
        cam = default_camera(args.scene, args.kind, args.width, args.height, sensor_index=args.sensor_index)
        d = dict(cam.to_dict(), comment=camera_note(args.kind, view))
    else:
        cam = default_camera(args.scene, args.kind, *fit_size(args.width, args.height, 320, 240))
        d = cam.to_dict()
    if args.out:
        write_text_atomic(args.out, json.dumps(d, indent=2) + "\n")
        print(f"wrote {args.out} ({cam.type}, {cam.width}x{cam.height})")
    else:
        print(json.dumps(d, indent=2))
    return 0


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

    xml = is_xml_scene(args.scene)
    overrides = _render_overrides(args)
    spp = args.spp if args.spp is not None else (None if xml else 64)
    cam = _camera_arg(args.camera, args.scene, args.width, args.height, args.sensor_index, _params(args),
                      spp=1 if args.tile else (spp or 1))
    if args.tile:
        if Path(args.out).suffix.lower() != ".exr":
            raise CLIError(f"--tile: the output must be an .exr (written tile by tile), got {args.out!r}")
        tile_settings(args.scene, rfilter=args.filter, sampler=args.sampler, sensor_index=args.sensor_index,
                      params=_params(args))  # refused before anything renders
        if spp is None:
            spp = scene_settings(args.scene, args.sensor_index, _params(args))["spp"]
        set_variant(args.variant)

        t0 = _time.perf_counter()
        img = render_tiled(args.scene, cam, args.out, tile=args.tile, spp=spp, seed=args.seed, keep=True,
                           integrator=overrides.get("integrator"), rfilter=args.filter, sampler=args.sampler,
                           sensor_index=args.sensor_index, params=_params(args), progress=not args.quiet,
                           aovs=tuple(args.aov))
        png = Path(args.out).with_suffix(".png")
        write_png(png, img)
        print(f"wrote {args.out}, {png}  ({cam.type}, {cam.width}x{cam.height}, {spp} spp, tiles of {args.tile}, "
              f"box filter, independent sampler, {_time.perf_counter() - t0:.2f} s)")
        return 0
    res = render(args.scene, cam, spp=spp, seed=args.seed, variant=args.variant, aovs=args.aov,
                 progress=not args.quiet, sensor_index=args.sensor_index, params=_params(args), **overrides)
    paths = save_result(res, args.out)
    st = res.settings
    print(f"wrote {', '.join(map(str, paths))}  ({res.camera.type}, {cam.width}x{cam.height}, {st['spp']} spp, "
          f"{st['integrator']['type']}, {st['sampler']['type']} sampler, "
          f"{(st['film'].get('rfilter') or {'type': 'gaussian'})['type']} filter, {st['variant']}, "
          f"{res.seconds:.2f} s)")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    set_variant(args.variant) if args.variant or mi.variant() is None else None
    cam = _camera_arg(args.camera, args.scene, args.width, args.height, args.sensor_index, _params(args))
    sc = load_scene(args.scene, cam, spp=1, sensor_index=args.sensor_index, params=_params(args))
    res = check_scene(sc, cam, args.tol)
    print(f"{args.scene} / {cam.type}: {res.row()}  (tolerance {args.tol:g} px)")
    return 0 if res.ok else 1


def cmd_compare(args: argparse.Namespace) -> int:
    res, diff, report = compare_files(args.test, args.ref, ref_var=args.ref_var, spp=args.spp, alpha=args.alpha,
                                      criterion=args.criterion, psnr_min=args.psnr_min,
                                      rel_mse_max=args.rel_mse_max, out=args.out,
                                      ignore_settings=args.ignore_settings)
    print(res.summary())
    print(f"difference map: {diff} ({res.message})\nreport: {report}")
    return 0 if res.same else 1


def cmd_regress(args: argparse.Namespace) -> int:
    return run_suite(args.suite, update=args.update, report_dir=args.report, allow_outside=args.allow_outside)


def cmd_stereo(args: argparse.Namespace) -> int:
    cfg: dict = {}
    if args.config:
        if Path(args.config).suffix.lower() != ".toml":
            raise CLIError(f"CONFIG: expected a .toml file, got {args.config!r}")
        cfg = read_data_file(args.config, "CONFIG", CLIError)
        unknown = set(cfg) - {"out", "pairs", "kinds", "scenes", "width", "height", "spp", "seed", "stride",
                              "rectified", "rays", "baseline", "baseline_in", "viewpoints", "kind_pairs",
                              "kind_sampling", "split"}
        if unknown:
            raise CLIError(f"CONFIG {args.config}: unknown key(s) {sorted(unknown)}")

    def opt(name: str, default: object, lo: int = 1, hi: int | None = None) -> object:
        v = getattr(args, name)
        if v is not None:
            return v
        v = cfg.get(name, default)
        if name in cfg and name in ("pairs", "width", "height", "spp", "seed", "stride"):
            check_int(v, f"CONFIG {args.config}: `{name}`", lo, hi)
        if name in cfg and name in ("kinds", "scenes") and (
                not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v)):
            raise CLIError(f"CONFIG {args.config}: `{name}`: expected a non-empty list of names, got {v!r}")
        if name in cfg and name == "out" and (not isinstance(v, str) or not v.strip()):
            raise CLIError(f"CONFIG {args.config}: `out`: expected a folder name, got {v!r}")
        if name in cfg and name in ("rectified", "rays") and not isinstance(v, bool):
            raise CLIError(f"CONFIG {args.config}: `{name}`: expected true or false, got {v!r}")
        if name in cfg and name in ("baseline", "split") and (
                not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                   for x in v)):
            raise CLIError(f"CONFIG {args.config}: `{name}`: expected a list of numbers such as "
                           f"{'[0.03, 0.08]' if name == 'baseline' else '[0.8, 0.1, 0.1]'}, got {v!r}")
        if name in cfg and name in ("baseline_in", "viewpoints", "kind_sampling") and not isinstance(v, str):
            raise CLIError(f"CONFIG {args.config}: `{name}`: expected a string, got {v!r}")
        if name in cfg and name == "kind_pairs" and (
                not isinstance(v, list) or not v or not all(isinstance(p, list) and len(p) == 2
                                                            and all(isinstance(k, str) for k in p) for p in v)):
            raise CLIError(f"CONFIG {args.config}: `kind_pairs`: expected a list of [KIND, KIND] pairs such as "
                           f"[[\"two-slit\", \"pencil\"]], got {v!r}")
        return v

    out = opt("out", None)
    if out is None:
        raise CLIError("--out: a dataset folder is required (or `out` in CONFIG)")
    kinds = opt("kinds", None)
    scenes_ = opt("scenes", None)
    generate(out, pairs=opt("pairs", 4), kinds=list(kinds) if kinds else None,
             scene_names=list(scenes_) if scenes_ else None, width=opt("width", 320),
             height=opt("height", 240), spp=opt("spp", 64), seed=opt("seed", 0, 0, SEED_MAX),
             stride=opt("stride", 1), command="lincam " + " ".join(sys.argv[1:]), variant=args.variant,
             executor=args.executor, address=args.address, workers=args.workers, gpus_per_task=args.gpus,
             rectified=bool(opt("rectified", False)), rays=bool(opt("rays", False)), baseline=opt("baseline", None),
             baseline_in=opt("baseline_in", "depth"), viewpoints=opt("viewpoints", "default"),
             kind_pairs=opt("kind_pairs", None), kind_sampling=opt("kind_sampling", "cycle"),
             split=opt("split", None))
    return 0


def cmd_batch(args: argparse.Namespace) -> int:
    return run_batch(args.file, executor=args.executor, address=args.address, workers=args.workers,
                     gpus_per_task=args.gpus, allow_outside=args.allow_outside)


def _vec(text: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,z, got {text!r}") from None
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"expected three comma-separated finite numbers, got {text!r}")
    return v  # type: ignore[return-value]


def cmd_panorama(args: argparse.Namespace) -> int:
    set_variant(args.variant)
    out = Path(args.out)
    xml = is_xml_scene(args.scene)
    spec = PanoramaSpec()
    vfov, depth, radius, centre = args.vfov or 60.0, args.depth or 7.0, args.radius or 0.032, args.centre
    if xml:  # the path runs along the scene sensor's right vector, centred on its eye, in the scene's units
        view = scene_view(args.scene, args.sensor_index)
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
    if args.scene not in scenes.SCENES and not Path(args.scene).is_file():
        raise CLIError(f"--scene: unknown scene {args.scene!r}: not a standard scene ({', '.join(scenes.SCENES)}) "
                       "and not a Mitsuba XML file")
    sc = scene_viewpoint(args.scene)  # an XML scene: tiles around its sensor's view
    unit = scene_view(args.scene).depth[1] / 4.0 if is_xml_scene(args.scene) else 1.0
    grid = (args.grid[0], args.grid[1])
    if args.mosaic == "faux-animation":
        if out.suffix and out.suffix.lower() != ".png" and not out.is_dir():
            raise CLIError(f"--out: faux-animation writes PNG frames: expected a folder or a name ending in .png "
                           f"(x.png -> x_000.png, ...), got {args.out!r}")
        mosaic_frames(args.scene, out, args.frames, args.width, args.height, spp=args.spp, strength=args.strength,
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
    img = render_mosaic(args.scene, m, spp=args.spp, seed=args.seed)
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


class _Parser(argparse.ArgumentParser):
    """argparse with lincam's error convention: one line ``lincam: error: COMMAND: ...`` and exit 2 (the
    usage block is one ``--help`` away, and the line says so)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        cmd = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        where = f"{cmd}: " if cmd else ""
        help_hint = f"lincam {cmd} --help" if cmd else "lincam --help"
        self.exit(2, f"lincam: error: {where}{message} (see `{help_hint}`)\n")


def _show_defaults(parser: argparse.ArgumentParser) -> None:
    """Add "(default: X)" to the help of every option (of every command) whose default means something and whose
    help does not say it already, as argparse.ArgumentDefaultsHelpFormatter would (it skips options without
    help, and prints "default: None")."""
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sp in a.choices.values():
                _show_defaults(sp)
            continue
        d = a.default
        if not a.option_strings or d is None or d is False or d == () or d == [] or d == argparse.SUPPRESS \
                or a.nargs == 0:
            continue
        if a.help == argparse.SUPPRESS or (a.help and "default" in a.help.lower()):
            continue
        shown = ",".join(map(str, a.default)) if isinstance(a.default, (tuple, list)) else "%(default)s"
        a.help = f"{a.help} (default: {shown})" if a.help else f"default: {shown}"


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="lincam", description="Multiperspective rendering with linear cameras "
                "(pinhole, orthographic, two-slit, pushbroom, pencil, oblique) in Mitsuba 3.")
    p.add_argument("--version", action="version", version=f"lincam {cameras.__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    d = sub.add_parser("demo", help="render every camera kind on the standard scenes, contact sheet and checks")
    d.add_argument("--out", default="outputs/demo", help="output folder (default: outputs/demo)")
    d.add_argument("--width", type=_positive, default=192)
    d.add_argument("--height", type=_positive, default=144)
    d.add_argument("--spp", type=_positive, default=256,
                   help="samples per pixel (default: 256, enough for a clean contact sheet)")
    d.add_argument("--scenes", type=_csv_nonempty, default=None,
                   help="comma-separated scene names (default: cornell-box, checker-room, markers, street)")
    d.add_argument("--kinds", type=_csv_nonempty, default=None, help="comma-separated camera kinds (default: all)")
    d.add_argument("--variant", default=None,
                   help="Mitsuba variant (default: cuda_ad_rgb with a GPU, else llvm_ad_rgb)")
    d.set_defaults(func=cmd_demo)

    def scene_camera(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("scene", metavar="SCENE", help="standard scene name (see `lincam scenes`) or Mitsuba XML file")
        sp.add_argument("--camera", required=True, metavar="CAMERA",
                        help="camera file (JSON/TOML), or a kind name for the scene's default view")
        sp.add_argument("--width", type=_positive, default=None,
                        help="image width (default: 320 for a kind, the XML sensor's film or the camera file's; "
                             "one of --width/--height alone keeps the aspect ratio; a camera file given another "
                             "aspect is reframed: its horizontal extent kept, more or less seen above and below)")
        sp.add_argument("--height", type=_positive, default=None, help="image height (default: 240, as --width)")
        sp.add_argument("--variant", default=None, help="Mitsuba variant (llvm_ad_rgb, cuda_ad_rgb, scalar_rgb, ...)")
        _scene_args(sp)

    r = sub.add_parser("render", help="render a scene through a linear camera to EXR/PNG")
    scene_camera(r)
    r.add_argument("--out", required=True, help="output file, .exr (all channels + PNG preview) or .png")
    r.add_argument("--spp", type=_positive, default=None,
                   help="samples per pixel (default: 64; an XML scene: its sampler's sample_count)")
    r.add_argument("--integrator", default=None, metavar="TYPE",
                   help="Mitsuba integrator plugin replacing the scene's (path, ptracer, volpath, direct, ...)")
    r.add_argument("--max-depth", type=int, default=None, help="max_depth of --integrator")
    r.add_argument("--filter", choices=FILTERS, default=None,
                   help=f"reconstruction filter (default: {DEFAULT_FILTER} for standard scenes, as tiles, stereo "
                        f"and regress references; an XML scene: its film's)")
    r.add_argument("--sampler", choices=SAMPLERS, default=None,
                   help=f"Mitsuba sampler (default: {DEFAULT_SAMPLER} for standard scenes, as tiles, stereo and "
                        f"regress references; an XML scene: its own)")
    r.add_argument("--seed", type=_seed, default=0)
    r.add_argument("--aov", type=_csv, default=(), help="comma-separated AOVs: depth,position,normal,...")
    r.add_argument("--quiet", action="store_true", help="no progress display")
    r.add_argument("--tile", type=_positive, default=None, help="render crop windows of this size one at a time "
                   "into a tiled EXR and its PNG preview (peak render memory bounded by the tile; the same image as "
                   "the untiled render of the same flags, AOVs included; box filter and independent sampler only)")
    r.set_defaults(func=cmd_render)

    c = sub.add_parser("check", help="reprojection error of every pixel-centre hit point vs direct projection")
    scene_camera(c)
    c.add_argument("--tol", type=_NONNEGATIVE, default=1e-3, help="largest allowed error in pixels (default 1e-3)")
    c.set_defaults(func=cmd_check)

    k = sub.add_parser("classify", help="type of a 4x4 map: kind, eigenvalues, ambiguity locus")
    k.add_argument("matrix", nargs="+", metavar="MATRIX", help="16 numbers (row-major) or a file")
    k.add_argument("--rtol", type=_UNIT, default=cameras.admissible.DEFAULT_RTOL, help="rank tolerance")
    k.add_argument("--json", action="store_true")
    k.set_defaults(func=cmd_classify)

    m = sub.add_parser("camera", help="write the camera file of a kind at a standard scene's default view, or "
                       "matched to an XML scene's sensor")
    m.add_argument("kind", choices=cameras.VIEW_KINDS)
    m.add_argument("--scene", default="cornell-box", help="standard scene name or Mitsuba XML file")
    m.add_argument("--width", type=_positive, default=None, help="default 320 (an XML scene: its film's)")
    m.add_argument("--height", type=_positive, default=None, help="default 240 (an XML scene: its film's)")
    m.add_argument("--sensor-index", type=_nonneg, default=0, metavar="N",
                   help="XML scenes: the sensor to match (default 0)")
    m.add_argument("--out", default=None, help="camera file to write (default: print it)")
    m.set_defaults(func=cmd_camera)

    q = sub.add_parser("compare", help="are two renders the same beyond Monte Carlo noise? (exit 0 same, 1 "
                       "different, 2 unusable input)")
    q.add_argument("test", metavar="TEST", help="test image (EXR; PNG/JPEG for the PSNR comparison)")
    q.add_argument("ref", metavar="REF", help="reference: EXR (lincam references carry mean and variance)")
    q.add_argument("--ref-var", metavar="VAR", default=None, help="per-sample variance image of the reference")
    q.add_argument("--spp", type=_positive, default=None, help="samples per pixel of TEST (default: its header)")
    q.add_argument("--alpha", type=_UNIT, default=DEFAULT_ALPHA, help="significance level (default 0.01)")
    q.add_argument("--criterion", choices=("fwer", "mitsuba"), default="fwer",
                   help="fwer: any pixel rejected after Sidak; mitsuba: < 99.75%% of the pixels pass")
    q.add_argument("--psnr-min", type=_FINITE, default=None,
                   help=f"without variance: least PSNR in dB (default {DEFAULT_PSNR}; with an 8-bit PNG/JPEG input "
                        f"{DEFAULT_PSNR_8BIT}, on its 8-bit values with the rounding noise removed)")
    q.add_argument("--rel-mse-max", type=_POSITIVE_NUMBER, default=DEFAULT_REL_MSE,
                   help="without variance: largest relMSE")
    q.add_argument("--out", default=None, help="basename of the heat map / report (default: beside TEST)")
    q.add_argument("--ignore-settings", action="store_true",
                   help="compare even when the headers say camera, filter, spp or variant differ (sizes must match)")
    q.set_defaults(func=cmd_compare)

    def allow_outside(sp: argparse.ArgumentParser, what: str) -> None:
        sp.add_argument("--allow-outside", action="store_true", help=what)

    g = sub.add_parser("regress", help="render a suite of cases and compare each with its reference")
    g.add_argument("suite", metavar="SUITE.toml")
    g.add_argument("--update", action="store_true", help="rewrite the references (explicitly; nothing else does)")
    g.add_argument("--report", default=None, help="HTML report folder (default: beside the suite)")
    allow_outside(g, "--update: write references outside the suite's folder (.., absolute paths)")
    g.set_defaults(func=cmd_regress)

    st = sub.add_parser("stereo", help="synthetic stereo pairs with exact ground truth (matches, depth, F, E)")
    st.add_argument("config", metavar="CONFIG", nargs="?", default=None, help="TOML with the same keys (optional)")
    st.add_argument("--out", default=None, help="dataset folder (resumable: finished pairs are kept)")
    st.add_argument("--pairs", type=_positive, default=None, help="number of pairs (default 4)")
    st.add_argument("--kinds", type=_csv_nonempty, default=None, help="camera kinds, comma-separated (default: all)")
    st.add_argument("--scenes", type=_csv_nonempty, default=None,
                    help="scenes (default: checker-room,cornell-box,street)")
    st.add_argument("--width", type=_positive, default=None)
    st.add_argument("--height", type=_positive, default=None)
    st.add_argument("--spp", type=_positive, default=None)
    st.add_argument("--seed", type=_seed, default=None)
    st.add_argument("--stride", type=_positive, default=None, help="match every N-th pixel (default 1)")
    st.add_argument("--variant", default=None)
    st.add_argument("--rectified", action="store_const", const=True, default=None,
                    help="rectified pinhole pairs (Middlebury layout: disp0.pfm, calib.txt)")
    st.add_argument("--rays", action="store_const", const=True, default=None,
                    help="also write each view's ray field at pixel centres (rays0.npz, rays1.npz)")
    st.add_argument("--baseline", type=_floats, default=None, metavar="MIN,MAX",
                    help="baseline range (default 0.03,0.08 of the viewing distance; see --baseline-in)")
    st.add_argument("--baseline-in", dest="baseline_in", choices=("depth", "scene"), default=None,
                    help="--baseline as fractions of the viewing distance (depth, default) or in scene units")
    st.add_argument("--viewpoints", choices=("default", "random"), default=None,
                    help="view 0 at the scene's viewpoint, jittered (default), or anywhere in its eye region")
    st.add_argument("--kind-pairs", dest="kind_pairs", type=_kind_pairs, default=None, metavar="A/B,...",
                    help="ordered kind pairs to use (default: every ordered pair of --kinds)")
    st.add_argument("--kind-sampling", dest="kind_sampling", choices=("cycle", "random"), default=None,
                    help="cycle through the kind pairs (default) or draw one per pair")
    st.add_argument("--split", type=_floats, default=None, metavar="TRAIN,VAL,TEST",
                    help="assign pairs to train/val/test splits with these fractions (in dataset.json)")

    def executor_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--executor", choices=("ray",), default=None,
                        help="run one Ray task per pair/render (default: in this process)")
        sp.add_argument("--address", default=None, help="Ray cluster: auto, HOST:PORT (default: start a local one)")
        sp.add_argument("--workers", type=_positive, default=None, help="CPUs of the local Ray cluster")
        sp.add_argument("--gpus", type=_NONNEGATIVE, default=0.0, help="GPUs per task (a Ray resource; default 0)")

    executor_args(st)
    st.set_defaults(func=cmd_stereo)

    bt = sub.add_parser("batch", help="run a list of renders (JSON list or TOML [[render]]), optionally on Ray")
    bt.add_argument("file", metavar="FILE")
    executor_args(bt)
    allow_outside(bt, "write outputs outside the batch file's folder (.., absolute paths)")
    bt.set_defaults(func=cmd_batch)

    pa = sub.add_parser("panorama", help="a panorama of a long scene in one render (pushbroom, crossed-slits, "
                        "ODS stereo) or as a slit-scan")
    pa.add_argument("--scene", default="street", help="standard scene name or Mitsuba XML file (the path then "
                    "runs along its sensor's right vector)")
    pa.add_argument("--out", required=True, help="output .png or .exr (with --stereo: NAME_left/right.png)")
    pa.add_argument("--width", type=_positive, default=1024)
    pa.add_argument("--height", type=_positive, default=160)
    pa.add_argument("--spp", type=_positive, default=64)
    pa.add_argument("--seed", type=_seed, default=0)
    pa.add_argument("--start", type=_vec, default=None, help="path start x,y,z (default -16,1.2,3)")
    pa.add_argument("--end", type=_vec, default=None, help="path end x,y,z (default 16,1.2,3)")
    pa.add_argument("--look", type=_vec, default=None, help="viewing direction (default 0,0,-1)")
    pa.add_argument("--up", type=_vec, default=None)
    pa.add_argument("--vfov", type=_ANGLE, default=None,
                    help="vertical field of view, degrees (default 60; an XML scene: its sensor's)")
    pa.add_argument("--length", type=_POSITIVE_NUMBER, default=None,
                    help="XML scenes: the path's length in scene units (default: the width the scene's sensor "
                         "sees at the scene's median depth)")
    pa.add_argument("--sensor-index", type=_nonneg, default=0, metavar="N",
                    help="XML scenes: the sensor whose view places the path (default 0)")
    pa.add_argument("--slit-distance", type=_number(nonzero=True), default=None,
                    help="crossed-slits: the vertical slit's distance behind the path (default: pushbroom)")
    pa.add_argument("--method", choices=("linear", "slit-scan"), default="linear")
    pa.add_argument("--strips", type=_positive, default=64, help="slit-scan: number of pinhole strips")
    pa.add_argument("--depth", type=_POSITIVE_NUMBER, default=None,
                    help="slit-scan: depth at which strips join (default 7; an XML scene: its median depth)")
    pa.add_argument("--stereo", action="store_true", help="omnidirectional stereo (ODS) left/right panoramas")
    pa.add_argument("--radius", type=_POSITIVE_NUMBER, default=None, help="ODS viewing circle radius (half the IPD; "
                    "default 0.032, an XML scene: 0.0065 x its median depth)")
    pa.add_argument("--centre", type=_vec, default=None, help="ODS circle centre (default 0,1.2,2; an XML "
                    "scene: its sensor's eye)")
    pa.add_argument("--variant", default=None)
    pa.set_defaults(func=cmd_panorama)

    mo = sub.add_parser("mosaic", help="a cubist mosaic of General Linear Cameras rendered in one pass")
    mo.add_argument("mosaic", metavar="PRESET_OR_FILE", help="cubist, multi-center, faux-animation, pinhole, or a "
                    "mosaic JSON file")
    mo.add_argument("--scene", default="cornell-box", help="standard scene name or Mitsuba XML file (tiles "
                    "around its sensor's view)")
    mo.add_argument("--out", required=True, help="PNG (faux-animation: a folder for frame_0000.png, ..., or x.png "
                    "for x_000.png, ...)")
    mo.add_argument("--width", type=_positive, default=320)
    mo.add_argument("--height", type=_positive, default=240)
    mo.add_argument("--grid", type=_positive, nargs=2, default=(8, 6), metavar=("NX", "NY"))
    mo.add_argument("--strength", type=_FINITE, default=0.04, help="ray-field perturbation (default 0.04)")
    mo.add_argument("--frames", type=_positive, default=24, help="faux-animation frames")
    mo.add_argument("--spp", type=_positive, default=64)
    mo.add_argument("--seed", type=_seed, default=0)
    mo.add_argument("--save-mosaic", default=None, help="also write the mosaic JSON (to edit and re-render)")
    mo.add_argument("--variant", default=None)
    mo.set_defaults(func=cmd_mosaic)

    ga = sub.add_parser("gallery", help="render the gallery into outputs/gallery/")
    ga.add_argument("--out", default="outputs/gallery")
    ga.add_argument("--spp", type=_positive, default=128)
    ga.add_argument("--variant", default=None)
    ga.set_defaults(func=cmd_gallery)

    s = sub.add_parser("scenes", help="list the standard scenes")
    s.set_defaults(func=cmd_scenes)
    _show_defaults(p)
    return p


def _preflight(args: argparse.Namespace) -> None:
    """Checks common to every command, before any work: the image size and samples of commands that take
    ``--width``/``--height`` (and ``--spp``) against memory and Mitsuba's limits, and an output file name that
    cannot be written (a folder of that name, a wrong suffix) before minutes of rendering."""
    out = getattr(args, "out", None)
    if args.command in ("render", "camera", "panorama", "mosaic") and isinstance(out, str):
        faux = args.command == "mosaic" and args.mosaic == "faux-animation"
        if Path(out).is_dir() and not faux:
            raise IsADirectoryError(errno.EISDIR, f"cannot write {out}: it is a folder", out)
        if args.command == "render" and Path(out).suffix.lower() not in (".exr", ".png"):
            raise CLIError(f"--out: expected a file name ending in .exr or .png, got {out!r}")

    w, h, spp = getattr(args, "width", None), getattr(args, "height", None), getattr(args, "spp", None)
    if isinstance(w, int) and isinstance(h, int) and isinstance(spp, int):  # commands that render
        check_render_size(w, h, spp, what="--width/--height")


def _interrupted(e: BaseException) -> bool:
    """Whether ``e`` is, or was caused by, a Ctrl-C (Dr.Jit wraps a ``KeyboardInterrupt`` raised inside a
    custom operation, such as ``mi.render``, in a ``RuntimeError``; error translations keep it as context)."""
    seen: set[int] = set()
    stack: list[BaseException | None] = [e]
    while stack:
        x = stack.pop()
        if x is None or id(x) in seen:
            continue
        if isinstance(x, KeyboardInterrupt):
            return True
        seen.add(id(x))
        stack += [x.__cause__, x.__context__]
    return False


def _message(e: BaseException) -> str:
    """One line for the user: the exception's own message (never empty, never a traceback)."""
    if isinstance(e, KeyError) and e.args:
        msg = str(e.args[0])
    elif isinstance(e, OSError) and e.strerror and not str(e.strerror).startswith("cannot "):
        msg = f"{e.filename}: {os_reason(e)}" if e.filename else os_reason(e)
    elif isinstance(e, OSError) and e.strerror:
        msg = str(e.strerror)
    else:
        msg = str(e) or type(e).__name__
    return " ".join(msg.split()) if "\n" in msg else msg


def _show_warning(message: Warning | str, category: type, filename: str, lineno: int, file: Any = None,
                  line: str | None = None) -> None:
    """Warnings as one line ``lincam: warning: ...`` (lincam's own, e.g. an ill-conditioned camera, name
    their cause; where in the code they were raised does not help a user)."""
    text = " ".join(str(message).split())
    print(f"lincam: warning: {text}" + ("" if issubclass(category, UserWarning) else f" ({category.__name__})"),
          file=file or sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, and turn every failure into one line ``lincam: error: ...`` and an exit status.

    Exit status: 0 success; 1 an output could not be written (the previous file stays intact) or, for
    ``compare``/``regress``/``check``, the verdict "different"/"failed"; 2 bad input (and any error of those
    three commands); 70 an internal error (``LINCAM_DEBUG=1`` shows its traceback); 130 interrupted (Ctrl-C).
    """
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt:
        print("lincam: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    verdict = args.command in VERDICT_COMMANDS
    shown, warnings.showwarning = warnings.showwarning, _show_warning
    try:
        try:
            _preflight(args)
            return int(args.func(args) or 0)
        except Exception as e:
            if _interrupted(e):
                raise KeyboardInterrupt from e
            raise
    except KeyboardInterrupt:
        print("lincam: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `lincam classify ... | head`: the reader left, no traceback
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except WriteError as e:
        print(f"lincam: error: {_message(e)}", file=sys.stderr)
        return EXIT_USAGE if verdict else EXIT_FAILED
    except (CLIError, CameraError, RendererError, UnknownSceneError, UnknownVariantError, ImageIOError,
            PropertyError, FileNotFoundError, UnicodeError) as e:
        print(f"lincam: error: {_message(e)}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:  # writing: read-only folder, full disk, a folder in the way, ...
        print(f"lincam: error: {_message(e)}", file=sys.stderr)
        return EXIT_USAGE if verdict else EXIT_FAILED
    except MemoryError:
        print("lincam: error: out of memory (lower the size, --spp or the number of parallel workers)",
              file=sys.stderr)
        return EXIT_USAGE if verdict else EXIT_FAILED
    except RecursionError:
        print("lincam: error: an input is nested too deeply", file=sys.stderr)
        return EXIT_USAGE
    except Exception as e:
        if os.environ.get("LINCAM_DEBUG"):
            raise
        print(f"lincam: internal error: {type(e).__name__}: {_message(e)[:300]} (a bug in lincam; "
              "LINCAM_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        warnings.showwarning = shown



"""The ``lincam`` parser and entry point: every command's options, and every failure as one line."""

from __future__ import annotations

import argparse
import errno
import os
import re
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cameras
from cameras import CameraError
from cameras.atomic import check_output, os_reason
from cameras.safeio import InputFileError

from ..errors import ImageIOError, RendererError, UnknownSceneError, UnknownVariantError, WriteError
from ..pipeline.executor import check_gpus
from ..pipeline.limits import check_render_size
from ..pipeline.render import DEFAULT_FILTER, DEFAULT_SAMPLER, PASS_SAMPLES, PASSES, SAMPLERS
from ..pipeline.xmlscene import FILTERS
from ..plugins import PropertyError
from ..products.regression.compare import (
    CRITERIA,
    DEFAULT_ALPHA,
    DEFAULT_CRITERION,
    DEFAULT_PSNR,
    DEFAULT_PSNR_8BIT,
    DEFAULT_REL_MSE,
)
from .args import (
    _ANGLE,
    _FINITE,
    _NONNEGATIVE,
    _POSITIVE_NUMBER,
    _UNIT,
    EXIT_FAILED,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    VERDICT_COMMANDS,
    CLIError,
    _csv,
    _csv_nonempty,
    _floats,
    _GridAction,
    _kind_pairs_arg,
    _max_depth,
    _nonneg,
    _number,
    _positive,
    _scene_args,
    _seed,
    _size,
    _vec,
)
from .batch import cmd_batch
from .geometry import cmd_camera, cmd_classify, cmd_scenes
from .multiperspective import cmd_demo, cmd_gallery, cmd_mosaic, cmd_panorama
from .regression import cmd_compare, cmd_regress
from .render import cmd_check, cmd_info, cmd_render
from .stereo import cmd_stereo

__all__ = ["build_parser", "main"]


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


#: The help of every command's ``--variant``.
VARIANT_HELP = "Mitsuba variant (default: cuda_ad_rgb with a GPU, else llvm_ad_rgb; scalar_rgb is ~60x slower)"
_NUM = r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|-?(?:inf|infinity|nan)"
# a negative number, or a comma-separated list of numbers starting with one (--baseline -1,1; --split -1,1,1)
_NEGATIVE_NUMBER = re.compile(rf"^-(?:\d+\.?\d*|\.\d+|inf|infinity|nan)(?:[eE][-+]?\d+)?(?:,(?:{_NUM}))*$",
                              re.IGNORECASE)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="lincam", description="Multiperspective rendering with linear cameras "
                "(pinhole, orthographic, two-slit, pushbroom, pencil, oblique) in Mitsuba 3.")
    p.add_argument("--version", action="version", version=f"lincam {cameras.__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    d = sub.add_parser("demo", help="render every camera kind on the standard scenes, contact sheet and checks")
    d.add_argument("--out", default="outputs/demo", help="output folder (default: outputs/demo)")
    d.add_argument("--width", type=_size, default=192)
    d.add_argument("--height", type=_size, default=144)
    d.add_argument("--spp", type=_positive, default=256,
                   help="samples per pixel (default: 256, enough for a clean contact sheet)")
    d.add_argument("--scenes", type=_csv_nonempty, default=None,
                   help="comma-separated scene names (default: cornell-box, checker-room, markers, street)")
    d.add_argument("--kinds", type=_csv_nonempty, default=None, help="comma-separated camera kinds (default: all)")
    d.add_argument("--variant", default=None, help=VARIANT_HELP)
    d.set_defaults(func=cmd_demo)

    def scene_camera(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("scene", metavar="SCENE", help="standard scene name (see `lincam scenes`) or Mitsuba XML file")
        sp.add_argument("--camera", required=True, metavar="CAMERA",
                        help="camera file (JSON/TOML), or a kind name for the scene's default view")
        sp.add_argument("--width", type=_size, default=None,
                        help="image width (default: 320 for a kind, the XML sensor's film or the camera file's; "
                             "one of --width/--height alone keeps the aspect ratio; a camera file given another "
                             "aspect is reframed: its horizontal extent kept, more or less seen above and below)")
        sp.add_argument("--height", type=_size, default=None, help="image height (default: 240, as --width)")
        sp.add_argument("--variant", default=None, help="Mitsuba variant (llvm_ad_rgb, cuda_ad_rgb, scalar_rgb, ...)")
        _scene_args(sp)

    r = sub.add_parser("render", help="render a scene through a linear camera to EXR/PNG")
    scene_camera(r)
    r.add_argument("--out", required=True, help="output file, .exr (all channels + PNG preview) or .png")
    r.add_argument("--spp", type=_positive, default=None,
                   help="samples per pixel (default: 64; an XML scene: its sampler's sample_count)")
    r.add_argument("--integrator", default=None, metavar="TYPE",
                   help="Mitsuba integrator plugin replacing the scene's (path, ptracer, volpath, direct, ...)")
    r.add_argument("--max-depth", type=_max_depth, default=None, help="max_depth of --integrator")
    r.add_argument("--filter", choices=FILTERS, default=None,
                   help=f"reconstruction filter (default: {DEFAULT_FILTER} for standard scenes, as tiles, stereo "
                        f"and regress references; an XML scene: its film's)")
    r.add_argument("--sampler", choices=SAMPLERS, default=None,
                   help=f"Mitsuba sampler (default: {DEFAULT_SAMPLER} for standard scenes, as tiles, stereo and "
                        f"regress references; an XML scene: its own)")
    r.add_argument("--seed", type=_seed, default=0)
    r.add_argument("--aov", type=_csv, default=(), help="comma-separated AOVs: depth,position,normal,...")
    r.add_argument("--quiet", action="store_true", help="no progress display")
    r.add_argument("--passes", type=_positive, default=None,
                   help=f"render in this many sample passes, so progress shows percent and ETA (default: one pass "
                        f"per {PASS_SAMPLES:,} samples, at most {PASSES}); the image is the one-pass image of the "
                        f"same seed; independent sampler only")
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
    k.add_argument("--json", action="store_true", help="print the classification as JSON")
    k.set_defaults(func=cmd_classify)

    m = sub.add_parser("camera", help="write the camera file of a kind at a standard scene's default view, or "
                       "matched to an XML scene's sensor")
    m.add_argument("kind", choices=cameras.VIEW_KINDS, help="camera kind: " + ", ".join(cameras.VIEW_KINDS))
    m.add_argument("--scene", default="cornell-box", help="standard scene name or Mitsuba XML file")
    m.add_argument("--width", type=_size, default=None, help="default 320 (an XML scene: its film's)")
    m.add_argument("--height", type=_size, default=None, help="default 240 (an XML scene: its film's)")
    _scene_args(m)
    m.add_argument("--out", default=None, help="camera file to write (default: print it)")
    m.set_defaults(func=cmd_camera)

    q = sub.add_parser("compare", help="are two renders the same beyond Monte Carlo noise? (exit 0 same, 1 "
                       "different, 2 unusable input)")
    q.add_argument("test", metavar="TEST", help="test image (EXR; PNG/JPEG for the PSNR comparison)")
    q.add_argument("ref", metavar="REF", help="reference: EXR (lincam references carry mean and variance)")
    q.add_argument("--ref-var", metavar="VAR", default=None, help="per-sample variance image of the reference")
    q.add_argument("--spp", type=_positive, default=None, help="samples per pixel of TEST (default: its header)")
    q.add_argument("--alpha", type=_UNIT, default=DEFAULT_ALPHA, help="significance level (default 0.01)")
    q.add_argument("--criterion", choices=CRITERIA, default=DEFAULT_CRITERION,
                   help="pooled: global, block and clipped-scatter z-tests at alpha/3 each, valid for "
                        "heavy-tailed Monte Carlo noise; fwer: any pixel rejected after Sidak; mitsuba: < 99.75%% "
                        "of the pixels pass")
    q.add_argument("--psnr-min", type=_FINITE, default=None,
                   help=f"without variance: least PSNR in dB (default {DEFAULT_PSNR}; with an 8-bit PNG/JPEG input "
                        f"{DEFAULT_PSNR_8BIT}, on its 8-bit values with the rounding noise removed)")
    q.add_argument("--rel-mse-max", type=_POSITIVE_NUMBER, default=DEFAULT_REL_MSE,
                   help="without variance: largest relMSE")
    q.add_argument("--out", default=None, help="basename of the heat map / report (default: beside TEST)")
    q.add_argument("--ignore-settings", action="store_true",
                   help="compare even when the headers say camera, filter, spp or variant differ (sizes must match)")
    q.add_argument("--metric", choices=("flip",), default=None,
                   help="flip: also the NVIDIA FLIP perceptual difference (map <out>.flip.png and its mean; LDR for "
                        "8-bit inputs, HDR otherwise), beside the statistical verdict (needs flip-evaluator)")
    q.set_defaults(func=cmd_compare)

    def allow_outside(sp: argparse.ArgumentParser, what: str) -> None:
        sp.add_argument("--allow-outside", action="store_true", help=what)

    g = sub.add_parser("regress", help="render a suite of cases and compare each with its reference")
    g.add_argument("suite", metavar="SUITE.toml", help="the suite file (TOML: [defaults] and [[case]] tables)")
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
    st.add_argument("--width", type=_size, default=None, help="image width of each view (default 320)")
    st.add_argument("--height", type=_size, default=None, help="image height of each view (default 240)")
    st.add_argument("--spp", type=_positive, default=None, help="samples per pixel (default 64)")
    st.add_argument("--seed", type=_seed, default=None,
                    help="seed of the dataset: cameras, scenes and renders (default 0; one seed, one dataset)")
    st.add_argument("--stride", type=_positive, default=None, help="match every N-th pixel (default 1)")
    st.add_argument("--variant", default=None, help=VARIANT_HELP)
    st.add_argument("--rectified", action="store_const", const=True, default=None,
                    help="rectified pairs of pinhole, two-slit, pushbroom or pencil cameras, same-kind or mixed "
                         "(a pushbroom with a pushbroom only), and oblique/oblique pairs (resampled); Middlebury "
                         "layout: disp0/disp1.pfm, masks, calib.txt, rows.npz or resample.npz")
    st.add_argument("--rays", action="store_const", const=True, default=None,
                    help="also write each view's ray field at pixel centres (rays0.npz, rays1.npz)")
    st.add_argument("--flow", action="store_const", const=True, default=None,
                    help="also write each view's correspondences as optical flow (flow0.flo, flow1.flo: Middlebury)")
    st.add_argument("--baseline", type=_floats, default=None, metavar="MIN,MAX",
                    help="baseline range (default 0.03,0.08 of the viewing distance; see --baseline-in)")
    st.add_argument("--baseline-in", dest="baseline_in", choices=("depth", "scene"), default=None,
                    help="--baseline as fractions of the viewing distance (depth, default) or in scene units")
    st.add_argument("--viewpoints", choices=("default", "random"), default=None,
                    help="view 0 at the scene's viewpoint, jittered (default), or anywhere in its eye region")
    st.add_argument("--kind-pairs", dest="kind_pairs", type=_kind_pairs_arg, default=None, metavar="A/B,...",
                    help="ordered kind pairs to use (default: every ordered pair of --kinds)")
    st.add_argument("--kind-sampling", dest="kind_sampling", choices=("cycle", "random"), default=None,
                    help="cycle through the kind pairs (default) or draw one per pair")
    st.add_argument("--split", type=_floats, default=None, metavar="TRAIN,VAL,TEST",
                    help="assign pairs to train/val/test splits with these fractions (in dataset.json)")
    st.add_argument("--split-by", dest="split_by", choices=("pair", "scene"), default=None,
                    help="--split: draw each pair into a split (pair, default), or every pair of a scene into one "
                         "split, so that no scene is in two (scene)")

    def executor_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--executor", choices=("ray",), default=None,
                        help="run one Ray task per pair/render (default: in this process)")
        sp.add_argument("--address", default=None, help="Ray cluster: auto, HOST:PORT (default: start a local one)")
        sp.add_argument("--workers", type=_positive, default=None,
                        help="CPUs of the local Ray cluster (default: every CPU of this machine)")
        sp.add_argument("--gpus", type=_NONNEGATIVE, default=0.0, help="GPUs per task (a Ray resource; default 0)")

    executor_args(st)
    st.set_defaults(func=cmd_stereo)

    bt = sub.add_parser("batch", help="run a list of renders (JSON list or TOML [[render]]), optionally on Ray")
    bt.add_argument("file", metavar="FILE", help="the batch: a JSON list of jobs or TOML [[render]] tables")
    executor_args(bt)
    allow_outside(bt, "write outputs outside the batch file's folder (.., absolute paths)")
    bt.add_argument("--force", action="store_true",
                    help="render every job again, even one whose output exists with the same settings")
    bt.set_defaults(func=cmd_batch)

    pa = sub.add_parser("panorama", help="a panorama of a long scene in one render (pushbroom, crossed-slits, "
                        "ODS stereo) or as a slit-scan")
    pa.add_argument("--scene", default="street", help="standard scene name or Mitsuba XML file (the path then "
                    "runs along its sensor's right vector)")
    pa.add_argument("--out", required=True, help="output .png or .exr (with --stereo: NAME_left/right.png)")
    pa.add_argument("--width", type=_size, default=1024)
    pa.add_argument("--height", type=_size, default=160)
    pa.add_argument("--spp", type=_positive, default=64)
    pa.add_argument("--seed", type=_seed, default=0)
    pa.add_argument("--start", type=_vec, default=None, help="path start x,y,z (default -16,1.2,3)")
    pa.add_argument("--end", type=_vec, default=None, help="path end x,y,z (default 16,1.2,3)")
    pa.add_argument("--look", type=_vec, default=None, help="viewing direction (default 0,0,-1)")
    pa.add_argument("--up", type=_vec, default=None, help="up direction x,y,z (default 0,1,0; an XML scene: its "
                    "sensor's up)")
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
    pa.add_argument("--variant", default=None, help=VARIANT_HELP)
    pa.set_defaults(func=cmd_panorama)

    mo = sub.add_parser("mosaic", help="a cubist mosaic of General Linear Cameras rendered in one pass")
    mo.add_argument("mosaic", metavar="PRESET_OR_FILE", help="cubist, multi-center, faux-animation, pinhole, or a "
                    "mosaic JSON file")
    mo.add_argument("--scene", default="cornell-box", help="standard scene name or Mitsuba XML file (tiles "
                    "around its sensor's view)")
    mo.add_argument("--out", required=True, help="PNG (faux-animation: a folder for frame_0000.png, ..., or x.png "
                    "for x_000.png, ...)")
    mo.add_argument("--width", type=_size, default=320)
    mo.add_argument("--height", type=_size, default=240)
    mo.add_argument("--grid", nargs="+", action=_GridAction, default=(8, 6), metavar="NX,NY",
                    help="cells across and down, each split into two triangular tiles")
    mo.add_argument("--strength", type=_FINITE, default=0.04, help="ray-field perturbation (default 0.04)")
    mo.add_argument("--frames", type=_positive, default=24, help="faux-animation frames")
    mo.add_argument("--spp", type=_positive, default=64)
    mo.add_argument("--seed", type=_seed, default=0)
    mo.add_argument("--save-mosaic", default=None, help="also write the mosaic JSON (to edit and re-render)")
    mo.add_argument("--variant", default=None, help=VARIANT_HELP)
    mo.set_defaults(func=cmd_mosaic)

    ga = sub.add_parser("gallery", help="render the gallery into outputs/gallery/")
    ga.add_argument("--out", default="outputs/gallery")
    ga.add_argument("--spp", type=_positive, default=128)
    ga.add_argument("--variant", default=None, help=VARIANT_HELP)
    ga.set_defaults(func=cmd_gallery)

    s = sub.add_parser("scenes", help="list the standard scenes")
    s.set_defaults(func=cmd_scenes)

    inf = sub.add_parser("info", help="what a render's header says: size, channels, camera, settings")
    inf.add_argument("image", type=Path, metavar="IMAGE", help="an EXR (or PNG) written by lincam")
    inf.add_argument("--json", action="store_true", help="print the header as one JSON object")
    inf.set_defaults(func=cmd_info)
    _show_defaults(p)
    # -1e-3 or -inf (a matrix entry, a --strength) is a number, not an option: argparse knows only -1 and -0.001
    for parser in (p, *sub.choices.values()):
        parser._negative_number_matcher = _NEGATIVE_NUMBER
    return p


def _outputs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """The files a command will write, named by the option that gives them (before any work)."""
    out = getattr(args, "out", None)
    cmd = args.command
    if not isinstance(out, str) or cmd not in ("render", "camera", "panorama", "mosaic"):
        return []
    o = Path(out)
    if cmd == "mosaic" and args.mosaic == "faux-animation":
        files: list[tuple[str, Path]] = []
    elif cmd == "panorama" and args.stereo:
        files = [("--out", o.with_name(o.stem + "_left.png")), ("--out", o.with_name(o.stem + "_right.png"))]
    else:
        files = [("--out", o)]
        if cmd in ("render", "panorama") and o.suffix.lower() == ".exr":
            files.append(("--out (its .png preview)", o.with_suffix(".png")))
    if cmd == "mosaic" and args.save_mosaic is not None:
        files.append(("--save-mosaic", Path(args.save_mosaic)))
    return files


def _inputs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """The files a command reads, named by the option that gives them (names that are not files are left out)."""
    found = []
    for attr, what in (("scene", "SCENE"), ("camera", "--camera"), ("mosaic", "PRESET_OR_FILE"),
                       ("config", "CONFIG"), ("file", "FILE"), ("suite", "SUITE"), ("test", "TEST"), ("ref", "REF"),
                       ("ref_var", "--ref-var")):
        v = getattr(args, attr, None)
        if isinstance(v, str) and v and os.path.lexists(v):
            found.append((("--scene" if args.command in ("camera", "panorama", "mosaic") else what)
                          if attr == "scene" else what, Path(v)))
    for v in getattr(args, "matrix", None) or ():
        if isinstance(v, str) and os.path.lexists(v):
            found.append(("MATRIX", Path(v)))
    return found


def _same_file(a: Path, b: Path) -> bool:
    try:
        if os.path.exists(a) and os.path.exists(b) and os.path.samefile(a, b):
            return True
    except OSError:
        pass
    return os.path.abspath(a) == os.path.abspath(b) or a.resolve() == b.resolve()


#: Mitsuba integrators that need nested properties a command line cannot give (``--integrator TYPE`` only
#: sets ``type`` and ``max_depth``).
NESTED_INTEGRATORS = {"aov": "its `aovs` list (use --aov with another integrator)", "moment": "a nested integrator",
                      "stokes": "a nested integrator"}


def _mitsuba_input_error(e: BaseException) -> bool:
    """Whether ``e`` is Mitsuba refusing to build a scene from what the user gave (an unknown plugin, a
    property out of range): its parser's messages name the node and the property."""
    msg = str(e)
    return isinstance(e, RuntimeError) and ("[parser.cpp" in msg or "failed to instantiate" in msg
                                            or "[PluginManager]" in msg)


def _preflight(args: argparse.Namespace) -> None:
    """Checks common to every command, before any work: the image size and samples of commands that take
    ``--width``/``--height`` (and ``--spp``) against memory and Mitsuba's limits; an output file name that
    cannot be written (empty, a folder, a symbolic link, a device or FIFO of that name, a wrong suffix) or
    that is also an input of the command (it would be overwritten) before minutes of rendering."""
    out = getattr(args, "out", None)
    if isinstance(out, str) and out == "" and args.command != "compare":
        raise CLIError("--out: expected a file or folder name, got ''")
    if args.command in ("render", "camera", "panorama", "mosaic") and isinstance(out, str):
        faux = args.command == "mosaic" and args.mosaic == "faux-animation"
        if Path(out).is_dir() and not faux:
            raise IsADirectoryError(errno.EISDIR, f"cannot write {out}: it is a folder", out)
        if args.command == "render" and Path(out).suffix.lower() not in (".exr", ".png"):
            raise CLIError(f"--out: expected a file name ending in .exr or .png, got {out!r}")
        if args.command == "panorama" and not args.stereo and Path(out).suffix.lower() not in (".exr", ".png"):
            raise CLIError(f"--out: expected a file name ending in .exr (with a .png preview) or .png, got {out!r}")
        if args.command == "mosaic" and not faux and Path(out).suffix.lower() != ".png":
            raise CLIError(f"--out: expected a file name ending in .png, got {out!r}")
    if args.command == "mosaic" and getattr(args, "save_mosaic", None) is not None:
        if args.save_mosaic == "" or Path(args.save_mosaic).suffix.lower() != ".json":
            raise CLIError(f"--save-mosaic: expected a file name ending in .json, got {args.save_mosaic!r}")
    if getattr(args, "executor", None) == "ray":
        check_gpus(args.gpus, args.address)
    integ = getattr(args, "integrator", None)
    if isinstance(integ, str):
        if integ in NESTED_INTEGRATORS:
            raise CLIError(f"--integrator: {integ!r} needs {NESTED_INTEGRATORS[integ]}, which --integrator cannot "
                           "give; use it in an XML scene")
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", integ):
            raise CLIError(f"--integrator: expected a Mitsuba integrator plugin name (path, volpath, direct, ptracer, "
                           f"...), got {integ!r}")
    outputs, inputs = _outputs(args), _inputs(args)
    for i, (what, o) in enumerate(outputs):
        check_output(o)
        for what2, o2 in outputs[:i]:
            if _same_file(o, o2):
                raise CLIError(f"{what}: {str(o)!r} is also the file of {what2}; give them different names")
        for iwhat, ip in inputs:
            if _same_file(o, ip):
                raise CLIError(f"{what}: {str(o)!r} is also the input {iwhat} ({str(ip)!r}); writing it would "
                               "destroy the input: give another output name")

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
        # Mitsuba turns a Ctrl-C inside a Python plugin's constructor (a scene being loaded) into a RuntimeError
        # whose text ends with the plugin's traceback: "... KeyboardInterrupt"
        if isinstance(x, RuntimeError) and re.search(r"(^|\s)KeyboardInterrupt\s*$", str(x).strip()):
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
            PropertyError, InputFileError, FileNotFoundError, UnicodeError) as e:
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
        if _mitsuba_input_error(e):
            msg = re.sub(r"\[[A-Za-z_]+\.(cpp|h):\d+\]\s*", "", _message(e))  # no source tags, as elsewhere
            print(f"lincam: error: Mitsuba cannot build the scene: {msg[:400]}", file=sys.stderr)
            return EXIT_USAGE
        print(f"lincam: internal error: {type(e).__name__}: {_message(e)[:300]} (a bug in lincam; "
              "LINCAM_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        warnings.showwarning = shown

"""``lincam stereo``: a synthetic stereo dataset with exact ground truth."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cameras.camfile import read_data_file

from ..pipeline.limits import SEED_MAX, check_int
from ..products.stereo.dataset import generate
from .args import (
    CLIError,
    check_executor_options,
)

__all__ = ["cmd_stereo"]


def cmd_stereo(args: argparse.Namespace) -> int:
    cfg: dict = {}
    if args.config:
        if Path(args.config).suffix.lower() != ".toml":
            raise CLIError(f"CONFIG: expected a .toml file, got {args.config!r}")
        cfg = read_data_file(args.config, "CONFIG", CLIError)
        unknown = set(cfg) - {"out", "pairs", "kinds", "scenes", "width", "height", "spp", "seed", "stride",
                              "rectified", "rays", "flow", "baseline", "baseline_in", "viewpoints", "kind_pairs",
                              "kind_sampling", "split", "split_by"}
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
        if name in cfg and name in ("rectified", "rays", "flow") and not isinstance(v, bool):
            raise CLIError(f"CONFIG {args.config}: `{name}`: expected true or false, got {v!r}")
        if name in cfg and name in ("baseline", "split") and (
                not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                   for x in v)):
            raise CLIError(f"CONFIG {args.config}: `{name}`: expected a list of numbers such as "
                           f"{'[0.03, 0.08]' if name == 'baseline' else '[0.8, 0.1, 0.1]'}, got {v!r}")
        if name in cfg and name in ("baseline_in", "viewpoints", "kind_sampling", "split_by") and \
                not isinstance(v, str):
            raise CLIError(f"CONFIG {args.config}: `{name}`: expected a string, got {v!r}")
        if name in cfg and name == "kind_pairs" and (
                not isinstance(v, list) or not v or not all(isinstance(p, list) and len(p) == 2
                                                            and all(isinstance(k, str) for k in p) for p in v)):
            raise CLIError(f"CONFIG {args.config}: `kind_pairs`: expected a list of [KIND, KIND] pairs such as "
                           f"[[\"two-slit\", \"pencil\"]], got {v!r}")
        return v

    check_executor_options(args)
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
             rectified=bool(opt("rectified", False)), rays=bool(opt("rays", False)),
             flow=bool(opt("flow", False)), baseline=opt("baseline", None),
             baseline_in=opt("baseline_in", "depth"), viewpoints=opt("viewpoints", "default"),
             kind_pairs=opt("kind_pairs", None), kind_sampling=opt("kind_sampling", "cycle"),
             split=opt("split", None), split_by=opt("split_by", "pair"))
    return 0

"""``lincam compare`` and ``lincam regress``: verdicts on renders against references."""

from __future__ import annotations

import argparse

from ..products.regression.compare import compare_files
from ..products.regression.suite import run_suite

__all__ = ["cmd_compare", "cmd_regress"]


def cmd_compare(args: argparse.Namespace) -> int:
    res, diff, report = compare_files(args.test, args.ref, ref_var=args.ref_var, spp=args.spp, alpha=args.alpha,
                                      criterion=args.criterion, psnr_min=args.psnr_min,
                                      rel_mse_max=args.rel_mse_max, out=args.out,
                                      ignore_settings=args.ignore_settings, metric=args.metric)
    print(res.summary())
    print(f"difference map: {diff} ({res.message})\nreport: {report}")
    if res.flip is not None:
        print(f"FLIP ({res.flip['mode']}): mean {res.flip['mean']:.4f}; map {res.flip['map']} (magma: black 0, "
              "yellow-white 1); not part of the verdict")
    return 0 if res.same else 1


def cmd_regress(args: argparse.Namespace) -> int:
    return run_suite(args.suite, update=args.update, report_dir=args.report, allow_outside=args.allow_outside)

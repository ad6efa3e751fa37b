"""``lincam batch``: a list of renders, in process or on Ray."""

from __future__ import annotations

import argparse

from ..products.batch import run_batch
from .args import check_executor_options

__all__ = ["cmd_batch"]


def cmd_batch(args: argparse.Namespace) -> int:
    check_executor_options(args)
    return run_batch(args.file, executor=args.executor, address=args.address, workers=args.workers,
                     gpus_per_task=args.gpus, allow_outside=args.allow_outside,
                     force=args.force)

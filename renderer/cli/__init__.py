"""The ``lincam`` command line, on top of everything: one module per command group.

:mod:`~renderer.cli.main` (the parser and the entry point) imports the command modules
(:mod:`~renderer.cli.geometry`, :mod:`~renderer.cli.render`, :mod:`~renderer.cli.regression`,
:mod:`~renderer.cli.stereo`, :mod:`~renderer.cli.batch`, :mod:`~renderer.cli.multiperspective`), which share
:mod:`~renderer.cli.args`; they may import every layer of :mod:`renderer` below (products, pipeline, plugins).
A new command goes in the module of its group, and its options in :func:`~renderer.cli.main.build_parser`.
"""

from .main import build_parser, main

__all__ = ["build_parser", "main"]

"""Image regression testing: compare two renders, mean/variance references, suites and the pytest plugin.

Imports go downwards: :mod:`~renderer.products.regression.stats` (the z-tests, the pooled default among them)
at the bottom, then :mod:`~renderer.products.regression.compare` and
:mod:`~renderer.products.regression.references`, then :mod:`~renderer.products.regression.suite` and
:mod:`~renderer.products.regression.report` (the ``--lincam-report`` page), then
:mod:`~renderer.products.regression.pytest_plugin` (the ``lincam`` pytest entry point);
below the package: :mod:`renderer.pipeline`, :mod:`renderer.plugins`.
"""

"""What users make out of renders: stereo datasets, multiperspective pictures, regression tests, batches.

The upper layer of :mod:`renderer`: each product imports :mod:`renderer.pipeline`, :mod:`renderer.plugins`,
:mod:`renderer.errors`, :mod:`cameras` and :mod:`scenes`, and never another product or :mod:`renderer.cli`
(what two products share belongs in the pipeline). A new camera-driven product is a new sub-package here,
with its command in :mod:`renderer.cli`.

- :mod:`renderer.products.stereo`: synthetic stereo datasets with exact ground truth.
- :mod:`renderer.products.multiperspective`: panoramas, cubist mosaics, ODS pairs, the gallery and the demo.
- :mod:`renderer.products.regression`: compare two renders, references, suites and the pytest plugin.
- :mod:`renderer.products.batch`: a list of renders, in process or on Ray.
"""

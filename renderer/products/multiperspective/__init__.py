"""Multiperspective pictures: panoramas, cubist mosaics, ODS pairs, the gallery, the demo and contact sheets.

Imports go downwards: :mod:`~renderer.products.multiperspective.contact`,
:mod:`~renderer.products.multiperspective.mosaic` and :mod:`~renderer.products.multiperspective.panorama` at the
bottom, then :mod:`~renderer.products.multiperspective.gallery` and :mod:`~renderer.products.multiperspective.demo`;
below the package: :mod:`renderer.pipeline`, :mod:`renderer.plugins`, :mod:`cameras`, :mod:`scenes`.
"""

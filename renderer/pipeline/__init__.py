"""One render, from scene to checked image: the scene object (resolved once), XML handling, render, film and image
I/O, the per-pixel check, tiles, and where jobs run (in process or on Ray).

The middle layer of :mod:`renderer`. It imports :mod:`cameras`, :mod:`scenes`, :mod:`renderer.errors` and
:mod:`renderer.plugins`, never :mod:`renderer.products` or :mod:`renderer.cli`. Inside it, imports go
downwards: :mod:`~renderer.pipeline.progress`, :mod:`~renderer.pipeline.limits`,
:mod:`~renderer.pipeline.imageio` and :mod:`~renderer.pipeline.executor` at the bottom, then
:mod:`~renderer.pipeline.xmlscene`, :mod:`~renderer.pipeline.scene` (the only module that asks what kind a scene
is), :mod:`~renderer.pipeline.render`, :mod:`~renderer.pipeline.check` and :mod:`~renderer.pipeline.tiles`. A step
every product needs (a new output format, a new way to load a scene) goes here; something a user makes out of
renders goes in :mod:`renderer.products`.
"""

"""Film and sampler defaults of every sensor dict lincam builds (render, tiles, stereo, mosaics, references).

The bottom of :mod:`renderer.plugins`: no imports. A box filter keeps pixels independent estimates (what the
z-test of ``compare`` assumes) and lets tiles stitch exactly; the independent sampler is the one a tiled render
can reproduce pixel for pixel. Both are recorded in each EXR header.
"""

__all__ = ["DEFAULT_FILTER", "DEFAULT_SAMPLER", "FILTERS", "SAMPLERS"]

#: lincam's reconstruction filter for standard scenes, the same for ``render``, ``render --tile``, ``stereo``,
#: ``mosaic``, ``regress`` references and the pytest fixture.
DEFAULT_FILTER = "box"
#: lincam's sampler, the same everywhere ``DEFAULT_FILTER`` is.
DEFAULT_SAMPLER = "independent"

#: Mitsuba reconstruction filter plugin names accepted by ``--filter``.
FILTERS = ("box", "tent", "gaussian", "mitchell", "catmullrom", "lanczos")
#: Mitsuba sampler plugin names accepted by ``--sampler``.
SAMPLERS = ("independent", "stratified", "multijitter", "orthogonal", "ldsampler")

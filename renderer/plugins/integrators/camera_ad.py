"""Camera-parameter gradients: the `direct_camera_ad` integrator (Mitsuba's `prb` detaches camera rays)."""

from __future__ import annotations

from typing import Any

import drjit as dr
import mitsuba as mi

__all__ = ["register_integrators", "INTEGRATOR_NAME"]

INTEGRATOR_NAME = "direct_camera_ad"

_DOC = """Direct illumination whose derivatives follow the camera rays (``direct_camera_ad``).

Mitsuba 3.9's ``prb`` starts its loop with ``ray = mi.Ray3f(dr.detach(ray))``: gradients with respect to
sensor parameters are structurally zero there (scene-parameter gradients through lincam's sensors do work).
This reverse-mode integrator keeps the primary ray attached: the first hit point, the emitter sample and
the BSDF evaluation are differentiated with respect to ``retina_origin``, ``retina_ex`` and ``retina_ey``
of the ``linear`` sensor (or anything else the ray depends on). It computes one bounce of emitter-sampled
direct light plus directly visible emission; visibility (silhouette) discontinuities are not handled, as in
``prb``.

Example::

    scene = mi.load_dict({..., "integrator": {"type": "direct_camera_ad"}})
    params = mi.traverse(scene)
    dr.enable_grad(params["sensor.retina_origin"]); params.update()
    loss = dr.mean(mi.render(scene, params, spp=16), axis=None)
    dr.backward(loss); dr.grad(params["sensor.retina_origin"])
"""


def _make_class() -> type:
    from mitsuba.python.ad.integrators.common import RBIntegrator  # deferred: built for the active variant

    class DirectCameraAD(RBIntegrator):
        __doc__ = _DOC

        def sample(self, mode: Any, scene: Any, sampler: Any, ray: Any, depth: Any = None, δL: Any = None,
                   δaovs: Any = None, state_in: Any = None, active: Any = True, **kwargs: Any) -> tuple:
            primal = mode == dr.ADMode.Primal
            with dr.resume_grad(when=not primal):
                ray = mi.Ray3f(ray)
                si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=True, active=active)
                valid = mi.Bool(active) & si.is_valid()
                bsdf = si.bsdf(ray)
                ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(valid), True, valid)
                f = bsdf.eval(mi.BSDFContext(), si, si.to_local(ds.d), valid & (ds.pdf > 0))
                L = dr.select(valid, em_weight * f + si.emitter(scene).eval(si, valid), 0.0)
                if not primal and δL is not None:
                    dr.backward_from(δL * L)
            return dr.detach(L), valid, [], None

        def to_string(self) -> str:
            return "DirectCameraAD[]"

    return DirectCameraAD


def register_integrators(variant: str | None = None) -> None:
    """Register ``direct_camera_ad`` for the active variant when it is an AD variant."""
    v = variant or mi.variant()
    if v is None or "_ad_" not in v:
        return
    cls = _make_class()
    mi.register_integrator(INTEGRATOR_NAME, lambda props: cls(props))

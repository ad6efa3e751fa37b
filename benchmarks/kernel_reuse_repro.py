"""Why a second scene compiles a kernel of its own while the first is alive: a reproducer with Mitsuba alone.

Run: ``HOME=$(mktemp -d) .venv/bin/python benchmarks/kernel_reuse_repro.py`` (a cold kernel cache).

Four loads of Mitsuba's Cornell box with its built-in ``perspective`` sensor, each with another field of
view, rendered one after the other. ``keep``: every scene stays alive; ``release``: each is freed before
the next is loaded. The output lists each render's kernel hash and whether it was compiled, and the length
of the kernel's LLVM IR. Measured here (Mitsuba 3.9, Dr.Jit 1.5, llvm_ad_rgb)::

    keep     render 0: 9dd1b7 compiled (IR 184099 chars, 3 indirect-call table uses)
             render 1: 210613 compiled (IR 188330 chars, 6 indirect-call table uses)
             render 2: 3fd045 compiled (IR 188330 chars, 6 indirect-call table uses)
             render 3: 7133cf compiled (IR 188330 chars, 6 indirect-call table uses)
    release  render 0-3: 9dd1b7 reused (the first "keep" kernel, still in memory)

Cause: Dr.Jit compiles a virtual-function call (here the scene's emitter/BSDF dispatch) over the instance
ids registered in the call's domain at trace time. With one live Cornell box, a call with a single
possible target is emitted as a direct call; with two live scenes each domain holds twice the instances,
the new scene's objects get new ids, and the kernel contains an indirect call through a table indexed by
those ids (plus a larger per-instance data-offset table), so its hash changes. Freeing the earlier scene
frees its ids; the next scene's objects get the same ids and the same kernel is reused from memory.
"""

from __future__ import annotations

import gc

import drjit as dr
import mitsuba as mi


def cornell(fov: float) -> mi.Scene:
    d = mi.cornell_box()
    d["sensor"]["fov"] = fov
    d["sensor"]["film"].update(width=32, height=24)
    d["sensor"]["sampler"]["sample_count"] = 2
    return mi.load_dict(d)


def render_kernels(scene: mi.Scene) -> list[dict]:
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()
    mi.render(scene)
    hist = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    return hist


def main() -> None:
    mi.set_variant("llvm_ad_rgb")
    for mode in ("keep", "release"):
        alive = []
        rows = []
        for i in range(4):
            scene = cornell(30.0 + i)
            for k in render_kernels(scene):
                ir = k["ir"].getvalue() if "ir" in k else ""
                rows.append(f"render {i}: {k['hash'][:6]} {'reused' if k.get('cache_hit') else 'compiled'} "
                            f"(IR {len(ir)} chars, {ir.count('%callables')} indirect-call table uses)")
            if mode == "keep":
                alive.append(scene)
            del scene
            gc.collect()
        print(f"{mode:8s} " + "\n         ".join(rows))
        del alive
        gc.collect()


if __name__ == "__main__":
    main()

"""An image regression test with lincam's pytest fixture: copy this file into your tests/ as test_looks.py.

    pytest tests/test_looks.py --lincam-update-refs   # once: renders the references next to the file
                                                      # (tests/test_looks/...; reported as skipped)
    pytest tests/test_looks.py                        # from then on: render, pooled z-test against the reference
    pytest tests/test_looks.py --lincam-report report # the same, plus report/index.html of every comparison

Commit the reference EXRs. A failure is one message: what differs in the headers (camera, size, filter,
variant), the verdict, the report picture (test | reference | |z|, with its colour scale) and the JSON; the
obtained render is kept beside the reference as <name>.obtained.exr. The default criterion ("pooled") keeps
false alarms at or below alpha (1 %) for Monte Carlo noise at any spp (benchmarks/bench_false_alarm.py).
"""

from collections.abc import Callable

import cameras


def test_the_cornell_box_through_a_two_slit_camera(lincam_image_regression: Callable[..., None]) -> None:
    # a kind name: lincam's default viewpoint of the scene; reference tests/test_looks/<this test's name>.exr
    lincam_image_regression("cornell-box", "two-slit", spp=256, ref_spp=4096, width=24, height=18)


def test_a_camera_of_my_own(lincam_image_regression: Callable[..., None]) -> None:
    # any LinearCamera (or a camera file's path, relative to this file's folder); so is the reference path
    cam = cameras.look_at("oblique", [0.1, 0.0, 3.9], [0, 0, 0], fov=39.3, width=24, height=18)
    lincam_image_regression("cornell-box", cam, "refs/oblique.exr", spp=256, ref_spp=4096)

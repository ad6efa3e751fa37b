"""An image regression test with lincam's pytest fixture: copy this file into your tests/ as test_looks.py.

    pytest tests/test_looks.py --lincam-update-refs   # once: renders the references next to the file
                                                      # (tests/test_looks/...; reported as skipped)
    pytest tests/test_looks.py                        # from then on: render, z-test against the reference

Commit the reference EXRs. A failure names its report files (the test | reference | |z| picture and a JSON).
"""

from collections.abc import Callable

import cameras

#: Mitsuba's own rule (at least 99.75 % of pixel values pass the Sidak-corrected z-test) rather than the
#: fixture's default "fwer" (every value passes): at a few hundred samples per pixel, heavy-tailed Monte
#: Carlo noise (a rare sample on the light) rejects a pixel value now and then (benchmarks/bench_false_alarm.py).
CRITERION = "mitsuba"


def test_the_cornell_box_through_a_two_slit_camera(lincam_image_regression: Callable[..., None]) -> None:
    # a kind name: lincam's default viewpoint of the scene; reference tests/test_looks/<this test's name>.exr
    lincam_image_regression("cornell-box", "two-slit", spp=256, ref_spp=4096, width=24, height=18,
                            criterion=CRITERION)


def test_a_camera_of_my_own(lincam_image_regression: Callable[..., None]) -> None:
    # any LinearCamera (or a camera file's path); the reference path is relative to this file's folder
    cam = cameras.look_at("oblique", [0.1, 0.0, 3.9], [0, 0, 0], fov=39.3, width=24, height=18)
    lincam_image_regression("cornell-box", cam, "refs/oblique.exr", spp=256, ref_spp=4096, criterion=CRITERION)

"""Rectified stereo datasets beyond pinholes (issue 26): same-side visibility, disparities, masks, calibration."""

import mitsuba as mi
import numpy as np
import pytest

import cameras
import renderer
from renderer.plugins import sensor_dict
from renderer.products.stereo.truth import OCCLUDED, VISIBLE, dense_ground_truth

W, H = 64, 48


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def _wall_scene(cam):
    """One thin wall: a 4 x 4 rectangle in the plane z = 0 (normal +z), nothing else."""
    return mi.load_dict({"type": "scene", "sensor": sensor_dict(cam, spp=1),
                         "wall": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale([2.0, 2.0, 1.0])}})


@pytest.mark.parametrize("kind", ["pinhole", "two-slit"])
def test_a_wall_seen_from_its_two_sides_is_not_visible_in_both(kind):
    # view 0 in front of the wall, view 1 behind it: both see the same wall points, from opposite sides; the
    # occlusion test alone (view 1's ray hits X first) called them visible
    front = cameras.look_at(kind, [0.0, 0.0, 3.0], [0, 0, 0], fov=40, width=W, height=H)
    back = cameras.look_at(kind, [0.3, 0.0, -3.0], [0.3, 0, 0], fov=40, width=W, height=H)
    same_side = cameras.look_at(kind, [0.3, 0.0, 3.0], [0.3, 0, 0], fov=40, width=W, height=H)
    sc = _wall_scene(front)
    across = dense_ground_truth(sc, front, back)
    hits = np.isfinite(across["depth"])
    assert hits.sum() > 0.5 * W * H  # the wall fills most of view 0
    assert np.count_nonzero(across["status"] == VISIBLE) == 0
    assert np.count_nonzero(across["status"][hits] == OCCLUDED) > 0.3 * W * H
    assert np.all(np.isnan(across["corr"][across["status"] != VISIBLE]))
    # the control: a view on the same side sees those points, and they stay visible
    control = dense_ground_truth(sc, front, same_side)
    assert np.count_nonzero(control["status"] == VISIBLE) > 0.3 * W * H

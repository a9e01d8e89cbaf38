"""The door catalogue and URDF generation."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from safediff_core.sim.doors import (
    CATALOGUE,
    SEEN_DOOR_IDS,
    SEEN_WIDTH_RANGE,
    UNSEEN_DOOR_IDS,
    _build_catalogue,
    get_door,
    texture_image,
    write_urdf,
)


def test_catalogue_sizes_and_determinism():
    assert len(CATALOGUE) == 57 and len(SEEN_DOOR_IDS) == 45 and len(UNSEEN_DOOR_IDS) == 12
    assert _build_catalogue() == CATALOGUE


def test_unseen_doors_differ_in_appearance_and_size():
    seen_colours = {get_door(i).panel_rgb for i in SEEN_DOOR_IDS}
    unseen_colours = {get_door(i).panel_rgb for i in UNSEEN_DOOR_IDS}
    assert not seen_colours & unseen_colours
    widths = np.array([get_door(i).width for i in UNSEEN_DOOR_IDS])
    assert (widths < SEEN_WIDTH_RANGE[0]).sum() >= 4 and (widths > SEEN_WIDTH_RANGE[1]).sum() >= 4


def test_radius_is_not_a_function_of_width_alone():
    widths = np.array([s.width for s in CATALOGUE])
    radii = np.array([s.radius() for s in CATALOGUE])
    residual = radii - np.polyval(np.polyfit(widths, radii, 1), widths)
    assert residual.std() > 0.01, "the handle inset must vary independently of the width"


def test_unknown_door_id():
    with pytest.raises(ValueError, match="valid ids are 0..56"):
        get_door(60)


def test_urdf_loads_with_expected_joints(tmp_path):
    spec = get_door(50)
    path = write_urdf(spec, tmp_path)
    assert path == write_urdf(spec, tmp_path), "cached path is reused"
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(path), useFixedBase=True, globalScaling=0.9, physicsClientId=client)
        names = [p.getJointInfo(body, j, physicsClientId=client)[1].decode() for j in range(2)]
        assert names == ["door_hinge", "handle_mount"]
        handle = np.array(p.getLinkState(body, 1, physicsClientId=client)[4])
        assert np.allclose(handle, spec.grasp_point(0.9), atol=1e-4)
    finally:
        p.disconnect(client)


def test_texture_is_deterministic():
    spec = get_door(3)
    assert np.array_equal(texture_image(spec), texture_image(spec))
    assert texture_image(spec).shape == (64, 64, 3)

"""The door catalogue and URDF generation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from safediff_core.errors import ConfigError
from safediff_core.sim.doors import (
    CATALOGUE,
    PROXY_DOORS,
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
    with pytest.raises(
        ValueError, match=r"valid ids are 0..56 \(catalogue\), 57..59 \(real-proxy\) and 60..71 \(the stress doors\)"
    ):
        get_door(72)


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


def test_the_stress_doors_lie_outside_the_catalogue_and_within_the_arms_reach():
    from safediff_core.evaluation.config import EvalConfig
    from safediff_core.evaluation.evaluate import evaluate
    from safediff_core.sim.doors import STRESS_DOORS

    widths = [d.width for d in CATALOGUE]
    fractions = [d.handle_height / d.height for d in CATALOGUE]
    insets = [d.handle_inset for d in CATALOGUE]
    catalogue_colours = {d.panel_rgb for d in CATALOGUE} | {d.panel_rgb for d in PROXY_DOORS}
    for door in STRESS_DOORS:
        outside_width = not min(widths) <= door.width <= max(widths)
        outside_handle = not min(fractions) <= door.handle_height / door.height <= max(fractions)
        outside_handle |= not min(insets) <= door.handle_inset <= max(insets)
        assert outside_width or outside_handle, door
        assert door.panel_rgb not in catalogue_colours and get_door(door.door_id) == door
    metrics, _ = evaluate(EvalConfig("oracle", "stress", 24, workers=1), progress=False)
    assert metrics["SuR"] >= 95.0, "every stress door within the arm's reach: the oracle opens them"


def test_the_stress_split_is_never_generated_from():
    from safediff_core.data.generate import GenerateConfig

    with pytest.raises(ConfigError, match="--split stress is for evaluation only"):
        GenerateConfig("stress", Path("unused"), profile="smoke")

"""The force-reactive demonstrator: its relief is a fixed law of the observation, and every stored label
is the oracle's plan plus that law of the stored observation (recomputed here from the stored arrays)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from safediff_core.data.demonstrator import record_demonstration
from safediff_core.data.generate import GenerateConfig
from safediff_core.errors import ConfigError
from safediff_core.policies import OraclePlanner, PlannerContext
from safediff_core.policies.demonstrators import DEMONSTRATORS, labeller
from safediff_core.policies.planners import ArcFollowerConfig
from safediff_core.policies.reactive import ForceReactiveOracle, ReliefLaw
from safediff_core.sim.disturbance import DEFAULT_KIND
from safediff_core.sim.env import CameraConfig, DoorOpeningEnv
from safediff_core.task.regime import Regime


def _state(velocity) -> np.ndarray:
    state = np.zeros(27)
    state[7:10] = velocity
    return state


def test_the_relief_gives_way_across_the_arc_by_the_windows_weighted_force():
    law = ReliefLaw(gain=1.0, leak=0.3, stiffness_n_m=3000.0)
    window = np.tile([4.0, 10.0, 7.0], (8, 1))  # along the motion, across it, vertical
    relief = law.relief(_state([0.1, 0.0, 0.02]), window)
    weight = sum(0.7**k for k in range(8))
    np.testing.assert_allclose(relief, [0.0, -10.0 * weight / 3000.0, 0.0], atol=1e-12)
    newest_only = np.zeros((8, 3))
    newest_only[-1] = [0.0, 10.0, 0.0]  # the newest reading weighs 1, the oldest 0.7^7
    oldest_only = np.zeros((8, 3))
    oldest_only[0] = [0.0, 10.0, 0.0]
    assert law.relief(_state([0.1, 0, 0]), newest_only)[1] == pytest.approx(-10.0 / 3000.0)
    assert law.relief(_state([0.1, 0, 0]), oldest_only)[1] == pytest.approx(-10.0 * 0.7**7 / 3000.0)


def test_the_relief_is_capped_and_zero_while_the_tool_is_at_rest():
    law = ReliefLaw(max_offset_m=0.04)
    window = np.tile([0.0, 500.0, 0.0], (8, 1))
    assert np.linalg.norm(law.relief(_state([0.1, 0.0, 0.0]), window)) == pytest.approx(0.04)
    assert not law.relief(_state([0.001, 0.0, 0.3]), window).any(), "a vertical motion says nothing of the arc"
    with pytest.raises(ConfigError, match="ReliefLaw needs"):
        ReliefLaw(leak=1.0)


def test_the_laws_slope_along_a_profile_is_its_relief_per_newton_of_that_profile():
    from safediff_core.sim.disturbance import DisturbanceConfig
    from safediff_core.studies.force_use import lean_signatures

    law = ReliefLaw(gain=0.5, leak=0.5, stiffness_n_m=3000.0)
    signatures = lean_signatures(8, 10, DisturbanceConfig())  # the 25 N lean, held 0.3 s, at 10 Hz
    np.testing.assert_array_equal(signatures["lean_held"], [0, 0, 0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(signatures["lean_released"], [0, 0, 0, 0, 1, 1, 1, 0])
    for profile in (np.ones(8), *signatures.values()):
        window = np.zeros((8, 3))
        window[:, 1] = 2.0 * profile  # 2 N across the arc along the profile
        relief_mm = 1e3 * law.relief(_state([0.1, 0.0, 0.0]), window)[1]
        assert law.slope_mm_per_n(profile) == pytest.approx(relief_mm / 2.0)
    slopes = [law.slope_mm_per_n(p) for p in (np.ones(8), signatures["lean_held"], signatures["lean_released"])]
    assert slopes[0] < slopes[1] < slopes[2] < 0, "fewer and older readings ask for less relief"
    assert slopes[1] == pytest.approx(-1e3 * 0.5 / 3000.0 * 1.75)


def test_every_stored_label_is_the_oracles_plan_plus_the_law_of_its_stored_observation():
    regime = Regime(disturbance=DEFAULT_KIND)
    env = DoorOpeningEnv(dataclasses.replace(regime.env_config("train"), camera=CameraConfig(width=8, height=8)))
    try:
        demonstrator = labeller("reactive", ArcFollowerConfig())
        demo = record_demonstration(env, seed=3, door_id=4, demonstrator=demonstrator)
        oracle, angles = OraclePlanner(ArcFollowerConfig()), iter(demo.door_angles.astype(np.float64))
        oracle.reset(PlannerContext(env.arc, env.config.goal_angle, np.random.default_rng(0), lambda: next(angles)))
    finally:
        env.close()
    law = DEMONSTRATORS["reactive"]
    reliefs = []
    for state, window, label in zip(demo.states, demo.force_histories, demo.labels, strict=True):
        relief = law.relief(state, window)  # from the stored observation alone
        expected = oracle.plan({"state": state, "force_history": window})
        expected[:, :3] += relief
        np.testing.assert_allclose(label, expected, atol=2e-6)
        reliefs.append(relief)
    across = np.linalg.norm(np.asarray(reliefs), axis=1)
    assert across.max() > 2e-3, "under the lean the labels give way by millimetres"


def test_the_demonstrator_is_named_in_the_dataset_fingerprint_and_record():
    calm = GenerateConfig(split="train", out=Path("/nonexistent"))
    reactive = dataclasses.replace(calm, demonstrator="reactive")
    assert reactive.fingerprint() != calm.fingerprint()
    with pytest.raises(ConfigError, match="unknown --demonstrator 'teacher'"):
        dataclasses.replace(calm, demonstrator="teacher")
    assert isinstance(labeller("reactive", ArcFollowerConfig(), 5000.0), ForceReactiveOracle)
    assert labeller("reactive", ArcFollowerConfig(), 5000.0).law.stiffness_n_m == 5000.0
    assert type(labeller("oracle", ArcFollowerConfig())) is OraclePlanner

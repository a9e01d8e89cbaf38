"""The arm's stiffness as a task setting (``sim.stiffness``): the arm and the grasp in series, the arc
followers' lead schedule for a stiffer arm, and the settings that carry it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from conftest import MID_DOOR

from safediff_core.data.generate import GenerateConfig
from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.policies import OraclePlanner, run_episode
from safediff_core.policies.planners import ArcFollowerConfig, schedule_for_arm_stiffness
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.sim.stiffness import PAPER_ARM_STIFFNESS, series_stiffness
from safediff_core.studies.arm_schedule import best_exponents
from safediff_core.task.regime import Regime
from safediff_core.training.recipes import TrainConfig


@pytest.mark.parametrize("arm", [3000.0, 8000.0])
def test_a_held_target_off_the_handle_pulls_by_the_series_stiffness(arm):
    """A target 5 mm off the handle along the radius (which turns no door) settles at F = K_s e, the
    arm and the grasp in series, with the episode's own arm stiffness."""
    env = DoorOpeningEnv(EnvConfig(camera=None).with_arm_stiffness(arm))
    try:
        obs, _ = env.reset(seed=2, options={"door_id": MID_DOOR})
        radial = env.arc.grasp_offset.copy()
        radial[2] = 0.0
        radial /= np.linalg.norm(radial)
        target = np.asarray(obs["state"][:7], dtype=float).copy()
        target[:3] = env.arc.position(0.0) + 0.005 * radial
        for _ in range(8):
            _, _, _, _, info = env.step(target)
        expected = series_stiffness(float(env.params.ee_stiffness)) * 0.005
        assert abs(env.params.ee_stiffness - arm) < 500.0
        assert np.linalg.norm(info["force"]) == pytest.approx(expected, rel=0.25)
    finally:
        env.close()


def test_the_papers_arm_keeps_todays_schedule_and_a_stiffer_one_scales_it():
    config = ArcFollowerConfig()
    assert schedule_for_arm_stiffness(config, None) is config
    assert schedule_for_arm_stiffness(config, PAPER_ARM_STIFFNESS) == config
    stiff = schedule_for_arm_stiffness(config, 8000.0, lead_exponent=1.0, gain_exponent=2.0)
    r = series_stiffness(PAPER_ARM_STIFFNESS) / series_stiffness(8000.0)
    assert stiff.lead_bias_m == pytest.approx(config.lead_bias_m * r)
    assert stiff.max_lead_m == pytest.approx(config.max_lead_m * r)
    assert stiff.speed_gain_s == pytest.approx(config.speed_gain_s * r**2)
    assert (stiff.speed_m_s, stiff.horizon) == (config.speed_m_s, config.horizon)


def test_the_oracle_opens_a_door_softly_on_a_stiff_arm_with_its_schedule():
    env = DoorOpeningEnv(EnvConfig(camera=None).with_arm_stiffness(8000.0))
    try:
        planner = OraclePlanner(schedule_for_arm_stiffness(ArcFollowerConfig(), 8000.0))
        trace = run_episode(env, planner, seed=1, door_id=MID_DOOR).trace
    finally:
        env.close()
    assert trace["door_angle_deg"].max() >= 40.0 and trace["harmful_force"].max() < 5.0


def test_only_the_mean_of_the_arms_stiffness_moves():
    base = EnvConfig(camera=None)
    stiff = base.with_arm_stiffness(8000.0)
    assert stiff.randomization.ee_stiffness == (8000.0, base.randomization.ee_stiffness[1])
    assert dataclasses.replace(stiff, randomization=base.randomization) == base
    assert base.with_arm_stiffness(None) is base


@pytest.mark.parametrize(
    "build",
    [
        lambda: EvalConfig("oracle", "test_unseen", 4, regime=Regime(arm_stiffness=100.0)),
        lambda: GenerateConfig(split="train", out=Path("unused"), regime=Regime(arm_stiffness=1e6)),
        lambda: TrainConfig(rollout_regime=Regime(arm_stiffness=-3.0)),
    ],
)
def test_an_arm_stiffness_out_of_range_is_one_line_naming_the_field(build):
    with pytest.raises(ConfigError, match=r"arm.stiffness must lie in \[1000, 15000\] N/m"):
        build()


def test_settings_at_the_papers_arm_keep_their_records_and_fingerprints():
    assert "arm_stiffness" not in EvalConfig("oracle", "test_unseen", 4).record()
    assert (
        EvalConfig("oracle", "test_unseen", 4, regime=Regime(arm_stiffness=8000.0)).record()["arm_stiffness"] == 8000.0
    )
    calm = GenerateConfig(split="train", out=Path("unused"))
    stiff = dataclasses.replace(calm, regime=Regime(arm_stiffness=8000.0))
    assert calm.expert() == ArcFollowerConfig(horizon=16)
    assert stiff.fingerprint() != calm.fingerprint()
    assert stiff.env_config().randomization.ee_stiffness[0] == 8000.0


def _row(arm: float, a: float, b: float, sur: float, ticks: float) -> dict:
    return {"arm": arm, "lead_exponent": a, "gain_exponent": b, "split": "val", "SuR": sur, "ticks": ticks}


def test_the_fit_opens_every_door_first_then_keeps_the_papers_pace():
    rows = [
        _row(3000.0, 0.0, 0.0, 100.0, 34.0),
        _row(5000.0, 0.5, 2.0, 100.0, 36.0),
        _row(8000.0, 0.5, 2.0, 100.0, 37.0),
        _row(5000.0, 0.4, 2.0, 100.0, 34.0),  # the pace, but a door left shut on the stiffer arm
        _row(8000.0, 0.4, 2.0, 97.5, 34.0),
        _row(5000.0, 0.6, 3.0, 100.0, 39.0),
        _row(8000.0, 0.6, 3.0, 100.0, 40.0),
    ]
    assert best_exponents(rows) == (0.5, 2.0)
    with pytest.raises(ValueError, match="no pair of exponents opens"):
        best_exponents([r | {"SuR": 90.0} if r["arm"] == 8000.0 else r for r in rows])


@pytest.mark.parametrize("method", ["oracle", "geometric", "admittance", "proprio"])
def test_every_reference_plans_with_the_schedule_of_the_evaluated_arm(method):
    from safediff_core.evaluation.planners import make_planner

    stiff = make_planner(EvalConfig(method, "test_unseen", 4, regime=Regime(arm_stiffness=8000.0)))
    assert stiff.config == schedule_for_arm_stiffness(ArcFollowerConfig(), 8000.0)
    assert make_planner(EvalConfig(method, "test_unseen", 4)).config == ArcFollowerConfig()


def test_the_labels_teach_the_grasps_give_on_every_arm():
    """The first label sits on the true arc and the tool off it by F / K_grasp, so what the labels
    teach per newton is the grasp's give on a stiff arm too, not the 1 / K_s that undoing a plan error
    would take."""
    from safediff_core.studies.diagnosis import arm_label_slopes

    rows = arm_label_slopes((PAPER_ARM_STIFFNESS, 8000.0), episodes=2)["arms"]
    for row in rows:
        assert row["radial_mm_per_n"] == pytest.approx(-row["grasp_mm_per_n"], abs=0.015)
    assert [r["series_mm_per_n"] for r in rows] == pytest.approx([1e3 / series_stiffness(r["arm"]) for r in rows])

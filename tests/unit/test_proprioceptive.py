"""The proprioceptive rule: it opens doors from the robot state alone and reads nothing privileged."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from safediff_core.errors import ConfigError
from safediff_core.policies import PlannerContext, run_episode
from safediff_core.policies.proprioceptive import (
    ProprioceptiveConfig,
    ProprioceptivePlanner,
    catalogue_radius_prior,
    tangent_in_tool,
    turn_about_z,
)
from safediff_core.sim.arc import Z_AXIS
from safediff_core.sim.transforms import quat_from_axis_angle, quat_multiply, quat_to_matrix
from tests.conftest import nominal_params


class BlindfoldedRule(ProprioceptivePlanner):
    """The rule given a context whose geometry is NaN except the hinge side, and no door angle."""

    def reset(self, context: PlannerContext) -> None:
        nan = np.full(3, np.nan)
        arc = dataclasses.replace(context.arc, hinge=nan, grasp_offset=nan, orientation0=np.full(4, np.nan))
        super().reset(dataclasses.replace(context, arc=arc, door_angle=None))


def test_the_rule_opens_a_door_with_a_low_harmful_force(env):
    result = run_episode(env, ProprioceptivePlanner(), seed=0, params=nominal_params())
    assert result.failure is None and bool(result.trace["success"].iloc[0])
    assert result.trace["harmful_force"].mean() < 3.0
    assert result.trace["door_angle_deg"].iloc[-1] > 40.0


def test_the_rule_reads_only_the_state_and_the_hinge_side(env):
    seen = run_episode(env, ProprioceptivePlanner(), seed=1, params=nominal_params(door_id=7), record_plans=True)
    blind = run_episode(env, BlindfoldedRule(), seed=1, params=nominal_params(door_id=7), record_plans=True)
    assert np.isfinite(np.stack(blind.plans)).all()
    np.testing.assert_array_equal(np.stack(seen.plans), np.stack(blind.plans))


def test_a_wrong_radius_costs_little_when_replanning_every_tick(env):
    prior = catalogue_radius_prior()
    wrong = ProprioceptivePlanner(ProprioceptiveConfig(radius_m=1.3 * prior))
    result = run_episode(env, wrong, seed=0, params=nominal_params())
    assert result.failure is None and result.trace["harmful_force"].mean() < 4.0


def test_the_grasp_tangent_in_the_tool_frame_is_the_arcs(env):
    for door_id in (0, 7, 12, 48):
        env.reset(seed=door_id, options={"door_id": door_id})
        pose = env.tool_pose()
        tangent = quat_to_matrix(pose[3:]) @ tangent_in_tool(env.arc.axis_sign)
        assert math.degrees(math.acos(min(1.0, float(tangent @ env.arc.tangent(0.0))))) < 3.0


def test_turn_about_z_reads_the_yaw_between_two_orientations():
    q0 = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), math.pi / 2)
    q = quat_multiply(quat_from_axis_angle(Z_AXIS, 0.3), q0)
    assert turn_about_z(q, q0) == pytest.approx(0.3, abs=1e-9)


def test_a_radius_out_of_range_is_one_error_naming_the_field():
    with pytest.raises(ConfigError, match="radius_m"):
        ProprioceptiveConfig(radius_m=5.0)

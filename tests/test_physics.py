"""Physics sanity: the numbers the whole project rests on (issue #2 acceptance)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import nominal_params

from safediff_core.doors import DOOR_JOINT_LOWER, DOOR_JOINT_UPPER
from safediff_core.policies import GeometricPlanner, OraclePlanner, run_episode
from safediff_core.policies.planners import PlannerContext


def test_exact_arc_gives_small_harmful_force(env):
    trace = run_episode(env, OraclePlanner(), seed=0, params=nominal_params()).trace
    assert trace.door_angle_deg.max() >= 39.0, "the oracle should open the door 40 degrees"
    assert trace.harmful_force.mean() < 1.5
    assert trace.harmful_force.max() < 3.0
    assert bool(trace.success.iloc[0])


def test_hinge_error_gives_large_harmful_force(env):
    trace = run_episode(env, GeometricPlanner(hinge_error_m=0.03), seed=0, params=nominal_params()).trace
    assert trace.harmful_force.max() > 15.0


def test_lateral_offset_gives_large_harmful_force(env):
    planner = GeometricPlanner(hinge_error_m=0.0, lateral_offset_m=0.01)
    trace = run_episode(env, planner, seed=0, params=nominal_params()).trace
    assert trace.harmful_force.mean() > 15.0


def test_harmful_force_independent_of_friction_effective_force_not(env):
    low = run_episode(env, OraclePlanner(), seed=0, params=nominal_params(hinge_friction=1.0)).trace
    high = run_episode(env, OraclePlanner(), seed=0, params=nominal_params(hinge_friction=10.0)).trace
    assert abs(low.harmful_force.mean() - high.harmful_force.mean()) < 1.0
    assert high.effective_force.mean() > low.effective_force.mean() + 5.0


def test_constraint_force_matches_handle_force_torque_sensor(env):
    obs, _ = env.reset(seed=0, options={"params": nominal_params()})
    planner = OraclePlanner()
    planner.reset(PlannerContext(env.arc, env.config.goal_angle, np.random.default_rng(0)))
    gaps = []
    for _ in range(30):
        obs, _, terminated, truncated, info = env.step(planner.plan(obs)[0])
        gaps.append(np.linalg.norm(info["force"] - env.handle_sensor_force()))
        if terminated or truncated:
            break
    assert max(gaps) < 0.2


def test_same_seed_gives_identical_trace(env):
    first = run_episode(env, GeometricPlanner(0.02), seed=123, door_id=50).trace
    second = run_episode(env, GeometricPlanner(0.02), seed=123, door_id=50).trace
    assert first.equals(second)
    other = run_episode(env, GeometricPlanner(0.02), seed=124, door_id=50).trace
    assert not first.equals(other)


@pytest.mark.parametrize("door_id", [0, 49, 56])
def test_door_stays_within_joint_limits(env, door_id):
    trace = run_episode(env, OraclePlanner(), seed=7, door_id=door_id).trace
    angles = np.radians(trace.door_angle_deg)
    assert angles.min() >= DOOR_JOINT_LOWER - 1e-3
    assert angles.max() <= DOOR_JOINT_UPPER + 1e-3


def test_physics_blow_up_ends_episode_flagged(env):
    obs, _ = env.reset(seed=0, options={"params": nominal_params()})
    wild = np.concatenate([obs["state"][:3] + np.array([0.0, 0.0, 0.6]), obs["state"][3:7]])
    terminated, info = False, {}
    for _ in range(10):
        _, _, terminated, _, info = env.step(wild)
        if terminated:
            break
    assert terminated and info["failure"] is not None and info["failure"].startswith("physics")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(wild)


def test_invalid_action_is_refused(env):
    env.reset(seed=0, options={"params": nominal_params()})
    with pytest.raises(ValueError, match="7-D"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(7, np.nan))


def test_oracle_plan_is_a_function_of_the_observation(env):
    """The demonstrator carries no hidden phase or clock: the same observation gives the same plan,
    whatever was planned before (a hidden state is what a force-conditioned policy learns to read
    back from its own pull, issue #4)."""
    obs, _ = env.reset(seed=0, options={"params": nominal_params()})
    planner = OraclePlanner()
    planner.reset(PlannerContext(env.arc, env.config.goal_angle, np.random.default_rng(0)))
    first = planner.plan(obs)
    for _ in range(12):
        obs, *_ = env.step(planner.plan(obs)[0])
    later = planner.plan(obs)
    fresh = OraclePlanner()
    fresh.reset(PlannerContext(env.arc, env.config.goal_angle, np.random.default_rng(1)))
    np.testing.assert_array_equal(fresh.plan(obs), later)
    assert not np.allclose(first, later), "the plan should move on as the door opens"

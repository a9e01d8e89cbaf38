"""Physics sanity: the numbers the whole project rests on (issue #2 acceptance)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import nominal_params

from safediff_core.policies import GeometricPlanner, OraclePlanner, run_episode
from safediff_core.policies.planners import PlannerContext
from safediff_core.sim.doors import DOOR_JOINT_LOWER, DOOR_JOINT_UPPER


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


@pytest.mark.parametrize(("hinge_error_m", "tolerance_n"), [(None, 0.3), (0.02, 0.5)])
def test_grasp_force_matches_handle_force_torque_sensor(env, hinge_error_m, tolerance_n):
    """The compliant grasp's spring force (the default) against the handle's F/T sensor, on the exact arc
    and pressing with a 2 cm hinge error, after the first tick (the handle link's own acceleration from
    rest shows in the sensor); the rigid constraint's force is checked in ``test_grasp.py``."""
    obs, _ = env.reset(seed=0, options={"params": nominal_params()})
    planner = OraclePlanner() if hinge_error_m is None else GeometricPlanner(hinge_error_m=hinge_error_m)
    planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
    gaps = []
    for _ in range(30):
        obs, _, terminated, truncated, info = env.step(planner.plan(obs)[0])
        gaps.append(np.linalg.norm(info["force"] - env.handle_sensor_force()))
        if terminated or truncated:
            break
    assert max(gaps[1:]) < tolerance_n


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


def test_invalid_action_is_refused_naming_what_is_wrong(env):
    obs, _ = env.reset(seed=0, options={"params": nominal_params()})
    with pytest.raises(ValueError, match="7-D"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match=r"non-finite values \(\[0\] = nan, \[6\] = inf\)"):
        env.step(np.array([np.nan, 0.5, 1.0, 0.0, 0.0, 0.0, np.inf]))
    pose = obs["state"][:7].astype(float)
    for quat, norm in (([0.0, 0.0, 0.0, 0.0], "norm 0:"), ([0.0, 0.0, 1e-4, 0.0], "norm 0.0001:")):
        with pytest.raises(ValueError, match=f"quaternion .* has {norm} an orientation needs a quaternion"):
            env.step(np.concatenate([pose[:3], quat]))
    for scale in (0.3, 3.0):  # a drift off unit length, an RL policy's raw action: normalised
        env.step(np.concatenate([pose[:3], scale * pose[3:]]))


def test_oracle_plan_is_a_function_of_the_observation(env):
    """The demonstrator carries no hidden phase or clock: the same observation gives the same plan,
    whatever was planned before (a hidden state is what a force-conditioned policy learns to read
    back from its own pull, issue #4)."""
    obs, _ = env.reset(seed=0, options={"params": nominal_params()})
    planner = OraclePlanner()
    planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
    first = planner.plan(obs)
    for _ in range(12):
        obs, *_ = env.step(planner.plan(obs)[0])
    later = planner.plan(obs)
    fresh = OraclePlanner()
    fresh.reset(PlannerContext.of(env, np.random.default_rng(1)))
    np.testing.assert_array_equal(fresh.plan(obs), later)
    assert not np.allclose(first, later), "the plan should move on as the door opens"


def _impedance_law_with_numpy(gains, jac, tool, tool_quat, q, qd, target, rest, bias, limits):
    """The controller's law as its module docstring writes it, in plain numpy: the reference."""
    from safediff_core.sim.transforms import orientation_error

    twist = jac @ qd
    wrench = np.concatenate(
        [
            gains.stiffness * (target[:3] - tool) - gains.damping * twist[:3],
            gains.rot_stiffness * orientation_error(target[3:], tool_quat) - gains.rot_damping * twist[3:],
        ]
    )
    posture = gains.nullspace_stiffness * (rest - q) - gains.nullspace_damping * qd
    correction = np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(6), jac @ posture)
    return np.clip(jac.T @ (wrench - correction) + posture + bias, -limits, limits)


@pytest.mark.parametrize("seed", range(5))
def test_compiled_impedance_law_matches_the_numpy_formula(seed):
    from safediff_core.sim.impedance import IIWA14_TORQUE_LIMITS, ImpedanceController, ImpedanceGains
    from safediff_core.sim.transforms import quat_to_matrix

    rng = np.random.default_rng(seed)
    gains = ImpedanceGains(stiffness=rng.uniform(2500, 3500), damping=rng.uniform(80, 120))
    jac = rng.normal(size=(6, 7))
    link_pos, q, qd, rest, bias = (
        rng.normal(size=3),
        rng.normal(size=7),
        rng.normal(size=7),
        rng.normal(size=7),
        rng.normal(size=7),
    )
    link_quat = rng.normal(size=4)
    link_quat /= np.linalg.norm(link_quat)
    target = np.concatenate([link_pos + rng.normal(scale=0.02, size=3), rng.normal(size=4)])
    target[3:] /= np.linalg.norm(target[3:])
    offset = 0.045
    controller = ImpedanceController(gains, rest, offset)
    as_tuple = lambda a: tuple(a.tolist())  # noqa: E731 - PyBullet hands the controller tuples
    tau = controller.torques(
        tuple(map(as_tuple, jac[:3])),
        tuple(map(as_tuple, jac[3:])),
        as_tuple(link_pos),
        as_tuple(link_quat),
        as_tuple(q),
        as_tuple(qd),
        as_tuple(target),
        as_tuple(bias),
    )
    tool = link_pos + quat_to_matrix(link_quat) @ np.array([0.0, 0.0, offset])
    expected = _impedance_law_with_numpy(gains, jac, tool, link_quat, q, qd, target, rest, bias, IIWA14_TORQUE_LIMITS)
    assert np.abs(expected).max() > 1.0, "the case should produce real torques"
    np.testing.assert_allclose(tau, expected, rtol=1e-9, atol=1e-9)


def test_non_finite_torques_are_reported_as_none():
    from safediff_core.sim.impedance import ImpedanceController, ImpedanceGains

    controller = ImpedanceController(ImpedanceGains(), np.zeros(7), 0.0)
    rows = tuple((0.1,) * 7 for _ in range(3))
    zeros7 = (0.0,) * 7
    nan_target = (float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert controller.torques(rows, rows, (0.0,) * 3, (0.0, 0.0, 0.0, 1.0), zeros7, zeros7, nan_target, zeros7) is None

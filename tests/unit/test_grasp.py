"""The compliant grasp (``EnvConfig.grasp_stiffness``): a stable spring-damper between tool and handle
whose force says how far the tool sits off the handle, measured where the rigid grasp's was."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import MID_DOOR

from safediff_core.policies import GeometricPlanner, OraclePlanner, PlannerContext, run_episode
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig

STIFFNESS = 20000.0


@pytest.fixture(scope="module")
def compliant():
    environment = DoorOpeningEnv(EnvConfig(camera=None, grasp_stiffness=STIFFNESS, handle_ft_sensor=True))
    yield environment
    environment.close()


def _tool_and_handle(env: DoorOpeningEnv, obs: dict) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(obs["state"][:3], dtype=float), env.arc.position(env.privileged_door_angle())


def test_the_tool_gives_way_by_force_over_stiffness(compliant):
    """Under a 3 cm hinge error the arm presses the handle; at each tick the tool sits off the handle by
    about F / K_g (the damping term, D_g / K_g = 2.5 ms times the tool's speed relative to the handle,
    adds up to a few tenths of a millimetre)."""
    env = compliant
    obs, _ = env.reset(seed=3, options={"door_id": MID_DOOR})
    planner = GeometricPlanner(hinge_error_m=0.03)
    planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
    checked = 0
    for _ in range(25):
        obs, _, terminated, truncated, info = env.step(planner.plan(obs)[0])
        tool, handle = _tool_and_handle(env, obs)
        force = info["force"]
        if np.linalg.norm(force) > 5.0:
            assert np.linalg.norm(tool - handle) == pytest.approx(np.linalg.norm(force) / STIFFNESS, rel=0.5)
            checked += 1
        if terminated or truncated:
            break
    assert checked >= 5


def test_the_oracle_opens_softly_and_a_hinge_error_still_strains(compliant):
    oracle = run_episode(compliant, OraclePlanner(), seed=1, door_id=MID_DOOR).trace
    wrong = run_episode(compliant, GeometricPlanner(hinge_error_m=0.03), seed=1, door_id=MID_DOOR).trace
    assert oracle["door_angle_deg"].max() > 30.0 and oracle["harmful_force"].max() < 3.0
    assert wrong["harmful_force"].max() > 15.0


def test_the_rigid_grasp_keeps_the_tool_on_the_handle_and_reads_the_constraint():
    """``grasp_stiffness=None``: the point constraint holds the tool on the handle's arc (to half a millimetre)
    and its force agrees with the handle's F/T sensor."""
    env = DoorOpeningEnv(EnvConfig(camera=None, grasp_stiffness=None, handle_ft_sensor=True))
    try:
        obs, _ = env.reset(seed=0, options={"door_id": MID_DOOR})
        planner = GeometricPlanner(hinge_error_m=0.03)
        planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
        for _ in range(25):
            obs, _, terminated, truncated, info = env.step(planner.plan(obs)[0])
            tool, handle = _tool_and_handle(env, obs)
            assert np.linalg.norm(tool - handle) < 5e-4
            assert np.linalg.norm(info["force"] - env.handle_sensor_force()) < 0.2 + 0.02 * np.linalg.norm(
                info["force"]
            )
            if terminated or truncated:
                break
    finally:
        env.close()


def test_the_spring_kernel_is_the_formula():
    """``grasp_spring`` against the formula written with numpy, on a random configuration."""
    from safediff_core.sim.grasp import grasp_spring
    from safediff_core.sim.transforms import quat_to_matrix

    rng = np.random.default_rng(0)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    link, lin, qd = rng.normal(size=3), rng.normal(size=(3, 7)), rng.normal(size=7)
    hinge, offset, sign, k, d, q, dq = rng.normal(size=3), rng.normal(size=3), -1.0, 2e4, 50.0, 0.3, 0.7
    force, tool, handle = grasp_spring(
        tuple(link),
        tuple(quat),
        0.145,
        tuple(map(tuple, lin)),
        tuple(qd),
        tuple(hinge),
        tuple(offset),
        sign,
        k,
        d,
        q,
        dq,
    )
    c, s = np.cos(sign * q), np.sin(sign * q)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    expected_tool = link + quat_to_matrix(quat) @ np.array([0.0, 0.0, 0.145])
    expected_handle = hinge + rotation @ offset
    handle_velocity = np.cross([0.0, 0.0, sign * dq], rotation @ offset)
    expected = k * (expected_tool - expected_handle) + d * (lin @ qd - handle_velocity)
    assert np.allclose(tool, expected_tool) and np.allclose(handle, expected_handle)
    assert np.allclose(force, expected, rtol=1e-9)

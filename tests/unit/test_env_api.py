"""The Gymnasium-style interface: spaces, observation contents, seeding, close()."""

from __future__ import annotations

import numpy as np
import pytest

from safediff_core.sim.env import STATE_DIM, CameraConfig, DoorOpeningEnv, EnvConfig


@pytest.fixture(scope="module")
def camera_env():
    env = DoorOpeningEnv(EnvConfig(camera=CameraConfig(width=64, height=64)))
    yield env
    env.close()


def test_observation_matches_space(camera_env):
    obs, info = camera_env.reset(seed=1)
    assert camera_env.observation_space.contains(obs)
    assert obs["state"].shape == (STATE_DIM,)
    assert obs["image"].shape == (64, 64, 3) and obs["image"].dtype == np.uint8
    assert obs["force_history"].shape == (camera_env.config.force_history, 3)
    assert info["failure"] is None


def test_state_layout(camera_env):
    obs, _ = camera_env.reset(seed=2)
    state = obs["state"]
    assert np.allclose(state[:3], camera_env.arc.position(0.0), atol=1e-4), "tool starts on the handle"
    assert np.isclose(np.linalg.norm(state[3:7]), 1.0, atol=1e-5), "quaternion is unit"
    assert np.allclose(state[20:], 0.0), "arm starts at rest"


def test_step_returns_five_tuple_and_updates_history(camera_env):
    obs, _ = camera_env.reset(seed=3)
    target = camera_env.arc.pose(np.radians(1.0))
    obs, reward, terminated, truncated, info = camera_env.step(target)
    assert isinstance(reward, float) and not terminated and not truncated
    assert np.allclose(obs["force_history"][-1], obs["force"])
    assert {"harmful_force", "effective_force", "door_angle_deg", "force"} <= info.keys()


def test_reset_records_randomisation_draws(camera_env):
    camera_env.reset(seed=4)
    first = camera_env.params
    camera_env.reset(seed=4)
    assert camera_env.params == first
    camera_env.reset(seed=5)
    assert camera_env.params != first
    lo, hi = camera_env.config.randomization.scale_range
    assert lo <= first.scale <= hi


def test_unknown_door_is_refused(camera_env):
    with pytest.raises(ValueError, match="unknown door id 99"):
        camera_env.reset(seed=0, options={"door_id": 99})


def test_truncation_at_time_limit():
    env = DoorOpeningEnv(EnvConfig(camera=None, max_duration_s=0.3))
    obs, _ = env.reset(seed=0)
    hold = env.arc.pose(0.0)
    flags = [env.step(hold)[3] for _ in range(3)]
    assert flags == [False, False, True]
    env.close()
    env.close()  # idempotent


def test_disturbance_displaces_the_target():
    from safediff_core.policies import OraclePlanner, run_episode
    from safediff_core.sim.disturbance import disturbance_of_kind

    calm_env = DoorOpeningEnv(EnvConfig(camera=None))
    jump = disturbance_of_kind("target")
    rough_env = DoorOpeningEnv(EnvConfig(camera=None, disturbance=jump))
    calm = run_episode(calm_env, OraclePlanner(), seed=0, door_id=3).trace
    rough = run_episode(rough_env, OraclePlanner(), seed=0, door_id=3).trace
    assert rough.harmful_force_peak.max() > calm.harmful_force_peak.max() + 10.0
    assert not calm.disturbed.any()
    # A state is flagged when its sample time lies inside an impulse, [onset, onset + duration); a
    # sample exactly at an impulse edge (t = 2.0 or 2.1 s) depends on the accumulated 500 Hz clock.
    onsets, duration = jump.onsets(rough.t.max()), jump.duration_s
    for t, flagged in zip(rough.t, rough.disturbed, strict=True):
        near = any(o - 1e-6 <= t <= o + duration + 1e-6 for o in onsets)
        clearly_inside = any(o + 1e-6 < t < o + duration - 1e-6 for o in onsets)
        assert (flagged and near) or (not flagged and not clearly_inside), f"t = {t}"
    assert rough.disturbed.any()
    pushed = rough[rough.disturbed]
    # the push itself, about K x 3 cm (a state sampled at an impulse's very onset has barely felt it)
    assert pushed.harmful_force.median() > 50.0
    assert rough[~rough.disturbed].harmful_force.max() < 20.0, "the oracle is back on the arc between impulses"
    assert bool(rough.success.iloc[0]), "so it succeeds with the impulses exempt from the peak criterion"
    calm_env.close()
    rough_env.close()


def test_config_validation():
    with pytest.raises(ValueError, match="multiple of control_hz"):
        EnvConfig(physics_hz=500, control_hz=7)
    with pytest.raises(ValueError, match="goal_angle_deg"):
        EnvConfig(goal_angle_deg=120)

"""The environment as reinforcement-learning libraries use it: conventional spaces, nothing privileged in
the observation, a reward that does not pay for yanking the door, and the RL wrappers."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest

from safediff_core.sim.env import CameraConfig, DoorOpeningEnv, EnvConfig, RewardConfig
from safediff_core.sim.wrappers import FlatProprioception, PoseDeltaActions
from safediff_core.task.metrics import MetricsConfig


@pytest.fixture(scope="module")
def env():
    env = DoorOpeningEnv(EnvConfig(camera=None))
    yield env
    env.close()


def test_spaces_are_conventional_and_the_observation_holds_nothing_privileged():
    env = DoorOpeningEnv(EnvConfig(camera=CameraConfig(width=64, height=64)))
    assert env.action_space.dtype == np.float32 and env.action_space.shape == (7,)
    assert all(space.shape != () for space in env.observation_space.spaces.values()), "no 0-d Box"
    assert set(env.observation_space.spaces) == {"state", "force", "force_history", "image"}
    obs, _ = env.reset(seed=0)
    assert "door_angle" not in obs and env.observation_space.contains(obs)
    assert env.privileged_door_angle() == 0.0
    env.close()


def test_gymnasiums_own_checker_passes():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("safediff/DoorOpening-v0", config=EnvConfig(camera=CameraConfig(width=64, height=64)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice about unbounded forces and the absolute-pose actions
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_the_rewards_force_limit_is_the_success_rules():
    assert RewardConfig().max_harmful_n == MetricsConfig().max_force_n


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_random_yank_earns_nothing(env, seed):
    """One random absolute target swings the door past the success angle with a kilonewton of harmful
    force before physics fails: the tick earns no progress and pays the limit's penalty."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    _, reward, terminated, _, info = env.step(env.action_space.sample())
    assert terminated and info["failure"] is not None
    assert reward <= 0.0


def test_a_tick_pressed_into_the_handle_earns_nothing(env):
    """Along the arc but 2 cm too high: the door moves, the harmful force passes the limit without
    breaking anything, and the reward is the force's penalty alone."""
    env.reset(seed=5)
    target = env.arc.pose(env.privileged_door_angle() + env.arc.arc_step(0.012))
    target[2] += 0.02
    _, reward, _, _, info = env.step(target)
    assert info["failure"] is None and info["harmful_force_peak"] > RewardConfig().max_harmful_n
    assert reward == pytest.approx(-RewardConfig().harmful_weight * info["harmful_force_peak"])
    assert reward <= 0.0


def test_the_demonstrators_safe_plan_earns_a_positive_return(env):
    """The oracle (the demonstrator's plan without its perturbations) opens the door at about 1 N: its
    return is most of the opening. (The recorded demonstrations press 3-18 mm off the arc on purpose,
    above the force limit in most ticks, and the reward does not pay those ticks.)"""
    from safediff_core.policies import OraclePlanner, PlannerContext

    obs, _ = env.reset(seed=5)
    planner = OraclePlanner()
    planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(planner.plan(obs)[0])
        total, done = total + reward, terminated or truncated
    opened = np.radians(info["door_angle_deg"])
    assert 0.8 * opened < total < opened


def test_the_reward_formula_on_hand_made_ticks():
    config = RewardConfig(max_harmful_n=20.0, harmful_weight=0.001)
    assert config.reward(0.01, 2.0, None) == pytest.approx(0.01 - 0.002)
    assert config.reward(0.01, 20.5, None) == pytest.approx(-0.0205), "progress above the limit is not paid"
    assert config.reward(0.05, np.inf, "physics: handle force above limit") == pytest.approx(-0.02)
    with pytest.raises(ValueError, match="harmful_weight"):
        RewardConfig(harmful_weight=-1.0)


def test_pose_delta_actions_step_from_the_tool_and_stay_bounded(env):
    wrapped = PoseDeltaActions(env, max_step_m=0.02, max_turn_rad=0.1)
    wrapped.reset(seed=0)
    pose = env.tool_pose()
    assert wrapped.action_space.dtype == np.float32 and wrapped.action_space.shape == (6,)
    hold = wrapped.action(np.zeros(6, dtype=np.float32))
    assert np.allclose(hold, pose)
    step = wrapped.action(np.array([1, 0, 0, 0, 0, 5], dtype=np.float32))  # clipped to [-1, 1]
    assert np.isclose(step[0] - pose[0], 0.02) and np.isclose(np.linalg.norm(step[3:]), 1.0)
    turn = 2 * np.degrees(np.arccos(min(1.0, abs(float(np.dot(step[3:], pose[3:]))))))
    assert turn == pytest.approx(np.degrees(0.1), abs=1e-3)


def test_flat_proprioception_is_one_float32_vector(env):
    flat = FlatProprioception(env)
    obs, _ = flat.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (27 + 3 + 3 * env.config.force_history,)
    assert flat.observation_space.contains(obs)

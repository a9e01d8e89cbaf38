"""The demonstrator's perturbation cycles: position offsets orthogonal to the arc, orientation offsets
about random axes, both decaying with the cycle's rate; switching the orientation part off leaves every
other draw of a seed unchanged."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from safediff_core.data.demonstrator import perturbation_rotation, perturbed_action
from safediff_core.sim.randomization import RandomizationConfig, draw_episode_params
from safediff_core.sim.transforms import quat_conjugate, quat_multiply


def _draw(config: RandomizationConfig, seed: int = 3):
    return draw_episode_params(np.random.default_rng(seed), door_id=4, config=config, duration_s=4.5)


def test_orientation_cycles_are_drawn_after_everything_else():
    on = _draw(RandomizationConfig())
    off = _draw(RandomizationConfig(perturbation_rotation_range=(0.0, 0.0)))
    assert off.perturbation_rotations == ()
    assert dataclasses.replace(on, perturbation_rotations=()) == off
    angles = np.linalg.norm(np.asarray(on.perturbation_rotations), axis=1)
    low, high = RandomizationConfig().perturbation_rotation_range
    assert len(angles) == len(on.perturbation_amplitudes) and np.all((angles >= low) & (angles <= high))


def test_the_rotation_decays_with_its_cycle_and_turns_the_target_by_that_angle():
    params = _draw(RandomizationConfig())
    t0, k, vector = params.perturbation_starts[0], params.perturbation_decays[0], params.perturbation_rotations[0]
    assert np.allclose(perturbation_rotation(params, t0 - 1e-6), 0.0)
    later = min(params.perturbation_starts[1] - 1e-6, t0 + 0.4)
    assert np.allclose(perturbation_rotation(params, later), np.exp(-k * (later - t0)) * np.asarray(vector))
    state = np.array([0.5, 0.1, 0.9, 0.0, 0.0, 0.0, 1.0])
    rotation = perturbation_rotation(params, later)
    action = perturbed_action(state, np.array([0.01, 0.0, 0.0]), rotation)
    assert np.allclose(action[:3], state[:3] + [0.01, 0.0, 0.0])
    turn = quat_multiply(action[3:], quat_conjugate(state[3:]))
    assert 2 * np.arccos(min(1.0, abs(turn[3]))) == pytest.approx(np.linalg.norm(rotation), abs=1e-9)


def test_without_a_rotation_the_action_is_the_offset_state():
    state = np.array([0.5, 0.1, 0.9, 0.0, 0.0, 0.38268343, 0.92387953])
    action = perturbed_action(state, np.array([0.0, 0.003, -0.002]), np.zeros(3))
    assert np.array_equal(action[3:], state[3:]) and np.allclose(action[:3], state[:3] + [0.0, 0.003, -0.002])


class _CountingPlanner:
    """Plans the oracle's arc and counts its calls (a stand-in executor)."""

    def __init__(self) -> None:
        from safediff_core.policies import OraclePlanner

        self._oracle = OraclePlanner()
        self.horizon = self._oracle.horizon
        self.plans: list[np.ndarray] = []

    def reset(self, context) -> None:
        self._oracle.reset(context)

    def plan(self, obs):
        self.plans.append(self._oracle.plan(obs))
        return self.plans[-1]


def test_an_executor_runs_its_plans_in_chunks_and_the_oracle_labels_every_tick():
    from safediff_core.data.demonstrator import record_demonstration
    from safediff_core.errors import ConfigError
    from safediff_core.sim.env import CameraConfig, DoorOpeningEnv, EnvConfig

    env = DoorOpeningEnv(EnvConfig(camera=CameraConfig(width=8, height=8)))
    try:
        executor = _CountingPlanner()
        demo = record_demonstration(env, seed=0, door_id=4, executor=executor, execute=4)
        assert len(executor.plans) == -(-demo.length // 4)
        for tick in range(demo.length):
            np.testing.assert_allclose(demo.actions[tick], executor.plans[tick // 4][tick % 4], atol=1e-6)
        assert demo.labels.shape == (demo.length, 16, 7)
        with pytest.raises(ConfigError, match="execute"):
            record_demonstration(env, seed=0, door_id=4, execute=4)
    finally:
        env.close()

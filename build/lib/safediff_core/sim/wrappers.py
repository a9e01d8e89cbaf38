"""Gymnasium wrappers for reinforcement-learning clients (Stable-Baselines3 and the like).

The raw environment takes an absolute target pose, which a planner hands over directly; an RL policy
learns more easily in bounded, normalised relative actions and a flat observation vector:

* :class:`PoseDeltaActions`: the action is a bounded step from the tool's current pose, six numbers in
  [-1, 1] (translation, then a rotation vector), scaled by ``max_step_m`` and ``max_turn_rad``.
* :class:`FlatProprioception`: the non-image observations (state, force, force history) as one
  float32 vector; the image is dropped.

Three lines train an agent (``python -m pip install stable-baselines3``)::

    env = FlatProprioception(PoseDeltaActions(gymnasium.make("safediff/DoorOpening-v0")))
    model = stable_baselines3.PPO("MlpPolicy", env)
    model.learn(10_000)
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.sim.transforms import quat_from_axis_angle, quat_multiply


class PoseDeltaActions(gym.ActionWrapper):
    """Actions as bounded steps from the current tool pose, normalised to [-1, 1]^6.

    ``a[:3] * max_step_m`` is added to the tool position and the rotation vector ``a[3:] * max_turn_rad``
    (world frame) turns its orientation. The defaults bound one 0.1 s tick to 2 cm and 0.1 rad: twice
    what the demonstrator moves at its speed, so an agent can open the door at that pace, and small
    enough that one tick's error costs the arm's stiffness times 2 cm (about 60 N) at most.
    """

    def __init__(self, env: gym.Env, max_step_m: float = 0.02, max_turn_rad: float = 0.1) -> None:
        super().__init__(env)
        if not max_step_m > 0 or not max_turn_rad > 0:
            raise ConfigError(f"max_step_m and max_turn_rad must be > 0, got {max_step_m}, {max_turn_rad}")
        self.max_step_m = max_step_m
        self.max_turn_rad = max_turn_rad
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        delta = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        pose = self.env.unwrapped.tool_pose()
        position = pose[:3] + self.max_step_m * delta[:3]
        rotation = self.max_turn_rad * delta[3:]
        angle = float(np.linalg.norm(rotation))
        quat = pose[3:]
        if angle > 0.0:
            quat = quat_multiply(quat_from_axis_angle(rotation / angle, angle), quat)
        low, high = self.env.unwrapped.action_space.low[:3], self.env.unwrapped.action_space.high[:3]
        return np.concatenate([np.clip(position, low, high), quat / np.linalg.norm(quat)])


class FlatProprioception(gym.ObservationWrapper):
    """The observation as one float32 vector: the 27-D state, the force (3) and the force history (K x 3)."""

    KEYS = ("state", "force", "force_history")

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        spaces = env.observation_space.spaces
        low = np.concatenate([spaces[k].low.ravel() for k in self.KEYS]).astype(np.float32)
        high = np.concatenate([spaces[k].high.ravel() for k in self.KEYS]).astype(np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)

    def observation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([np.asarray(observation[k], dtype=np.float32).ravel() for k in self.KEYS])

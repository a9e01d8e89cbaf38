"""The environment driven by the most used RL client, Stable-Baselines3, as a new user would."""

from __future__ import annotations

import importlib.metadata
import warnings

import gymnasium
import pytest
from packaging.requirements import Requirement

import safediff_core.sim  # noqa: F401 - registers safediff/DoorOpening-v0
from safediff_core.sim.env import CameraConfig, EnvConfig
from safediff_core.sim.wrappers import FlatProprioception, PoseDeltaActions

SMALL = EnvConfig(camera=CameraConfig(width=64, height=64))


def _check(env) -> list[str]:
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    return [str(w.message) for w in caught]


def test_stable_baselines3_admits_our_gymnasium():
    bound = next(Requirement(r) for r in importlib.metadata.requires("stable-baselines3") if r.startswith("gymnasium"))
    assert bound.specifier.contains(importlib.metadata.version("gymnasium"))


def test_stable_baselines3_checks_the_raw_env_and_the_delta_actions_quiet_its_advice():
    raw = gymnasium.make("safediff/DoorOpening-v0", config=SMALL)
    advice = _check(raw.unwrapped)
    assert any("normalized Box action space" in w for w in advice), "absolute poses are not normalised"
    delta = PoseDeltaActions(gymnasium.make("safediff/DoorOpening-v0", config=SMALL))
    assert not any("action space" in w for w in _check(delta))
    assert not _check(FlatProprioception(delta))
    raw.close()
    delta.close()


@pytest.mark.parametrize(("policy", "wrap"), [("MultiInputPolicy", False), ("MlpPolicy", True)])
def test_ppo_learns_a_few_hundred_steps(policy, wrap):
    from stable_baselines3 import PPO

    env = gymnasium.make("safediff/DoorOpening-v0", config=SMALL)
    if wrap:
        env = FlatProprioception(PoseDeltaActions(env))
    model = PPO(policy, env, n_steps=128, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256
    env.close()

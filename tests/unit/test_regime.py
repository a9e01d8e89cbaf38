"""One regime reaches generation, the training's checkpoint selection and the evaluation alike."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
from pathlib import Path

import pytest

from safediff_core.data.generate import GenerateConfig, generate
from safediff_core.data.index import read_generation
from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import make_env_config
from safediff_core.sim.disturbance import DEFAULT_KIND, disturbance_of_kind
from safediff_core.task.regime import CALM, Regime
from safediff_core.training import TrainConfig
from safediff_core.training.loop import RolloutScorer

EVERY_AXIS = Regime(disturbance="tool_lean", disturbance_size=15.0, arm_stiffness=5000.0, grasp_shift_m=0.02)
"""A regime away from the calm task on every axis of the main simulator (``execute`` needs an executor
in generation; the shifts need a real-proxy split)."""


def _world(env_config):
    """What the regime sets in an environment, whatever its camera."""
    return (env_config.disturbance, env_config.randomization.ee_stiffness, env_config.grasp_shift_m)


def test_the_calm_regime_is_the_papers_task_and_records_nothing():
    assert Regime() == CALM and CALM.calm and CALM.record() == {} and CALM.options() == []
    env = CALM.env_config("train")
    assert env.disturbance is None and env.grasp_shift_m == 0.0
    assert env.randomization.ee_stiffness[0] == 3000.0


def test_every_axis_reaches_generation_training_selection_and_evaluation():
    expected = _world(EVERY_AXIS.env_config("train"))
    assert expected[0] == disturbance_of_kind("tool_lean", 15.0)
    assert expected[1][0] == 5000.0 and expected[2] == 0.02
    generation = GenerateConfig(split="train", out=Path("/nonexistent"), regime=EVERY_AXIS)
    assert _world(generation.env_config()) == expected
    assert generation.fingerprint() != GenerateConfig(split="train", out=Path("/nonexistent")).fingerprint()
    evaluation = EvalConfig("oracle", "train", 2, regime=EVERY_AXIS)
    assert _world(make_env_config(evaluation)) == expected
    scorer = RolloutScorer(1, 0, "train", TrainConfig(rollout_regime=EVERY_AXIS).rollout_regime)
    try:
        assert _world(scorer.envs[0].config) == expected
    finally:
        scorer.close()


def test_a_generated_dataset_records_its_grasp_shift(tmp_path):
    shifted = Regime(grasp_shift_m=0.02)
    config = GenerateConfig(split="train", out=tmp_path, profile="smoke", episodes=1, regime=shifted)
    generate(config, progress=False)
    record = read_generation(config.split_dir)
    assert record["grasp_shift_m"] == 0.02 and "--grasp-shift 0.02" in record["command"]
    assert record["fingerprint"] == config.fingerprint()


@pytest.mark.parametrize("prefix", ["", "rollout-"])
def test_the_options_a_regime_writes_parse_back_to_it(prefix):
    parser = argparse.ArgumentParser()
    Regime.add_arguments(parser, prefix=prefix)
    proxy = Regime(disturbance="door_push", disturbance_size=1.2, execute=4, shifts=("force sensor", "hinges"))
    for regime in (CALM, EVERY_AXIS, proxy):
        words = shlex.split(" ".join(regime.options(prefix)))
        assert Regime.from_arguments(parser.parse_args(words), prefix=prefix) == regime
    flag = parser.parse_args([f"--{prefix}disturbance"])
    assert Regime.from_arguments(flag, prefix=prefix) == Regime(disturbance=DEFAULT_KIND)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"disturbance": "gust"}, "unknown disturbance kind 'gust'"),
        ({"disturbance_size": 20.0}, "--disturbance-size sizes a disturbance"),
        ({"disturbance": "tool_lean", "disturbance_size": 500.0}, "force_n must be in"),
        ({"arm_stiffness": 1e6}, "--arm-stiffness must lie in"),
        ({"grasp_shift_m": 0.5}, "--grasp-shift must lie in"),
        ({"execute": 0}, "--execute must be an integer in [1, 64]"),
        ({"shifts": ("weather",)}, "unknown shift group(s) ['weather']"),
    ],
)
def test_a_bad_regime_is_one_line_naming_the_option(changes, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        dataclasses.replace(CALM, **changes)


def test_shifts_apply_to_a_real_proxy_split_only():
    with pytest.raises(ConfigError, match="shifts apply to the real-proxy splits only"):
        Regime(shifts=()).env_config("test_unseen")
    with pytest.raises(ConfigError, match="shifts apply to the real-proxy splits only"):
        GenerateConfig(split="train", out=Path("/nonexistent"), regime=Regime(shifts=("hinges",)))
    assert Regime(shifts=()).env_config("proxy_seen").force_sensor is None  # the main simulator's exact force

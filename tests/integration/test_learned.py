"""Train and evaluate SafeDiff through the CLI at tiny size; the planner inside the shared loop."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from safediff_core.data.generate import GenerateConfig, generate
from safediff_core.sim.disturbance import DEFAULT_KIND
from safediff_core.task.methods import learned_methods
from safediff_core.task.regime import Regime


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "safediff_core", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    generate(GenerateConfig(split="train", out=out, profile="smoke", episodes=6, episodes_per_shard=3), progress=False)
    return out


@pytest.mark.parametrize("method", learned_methods())
def test_train_then_evaluate_through_the_cli(dataset, tmp_path, method):
    run = tmp_path / method
    result = run_cli(
        "train", "--method", method, "--profile", "smoke", "--data", str(dataset), "--out", str(run), "--epochs", "1"
    )
    assert result.returncode == 0, result.stderr
    assert (run / "best" / "model.safetensors").exists() and (run / "train_log.csv").exists()
    stored = json.loads((run / "best" / "config.json").read_text())
    assert stored["method"] == method
    if method.startswith("safediff"):
        assert stored["model_config"]["tactile"] == (method == "safediff")
    out = tmp_path / "eval"
    result = run_cli(
        "evaluate",
        "--method",
        method,
        "--checkpoint",
        str(run / "best"),
        "--split",
        "test_unseen",
        "--episodes",
        "1",
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["method"] == method and metrics["episodes"] == 1


def test_wrong_checkpoint_is_refused(dataset, tmp_path):
    run = tmp_path / "v"
    assert (
        run_cli(
            "train",
            "--method",
            "safediff_v",
            "--profile",
            "smoke",
            "--data",
            str(dataset),
            "--out",
            str(run),
            "--epochs",
            "1",
        ).returncode
        == 0
    )
    result = run_cli(
        "evaluate",
        "--method",
        "safediff",
        "--checkpoint",
        str(run / "best"),
        "--split",
        "test_seen",
        "--episodes",
        "1",
        "--out",
        str(tmp_path / "e"),
    )
    assert result.returncode == 2 and "holds a 'safediff_v' model, not 'safediff'" in result.stderr


def test_untrainable_method_is_refused(dataset, tmp_path):
    result = run_cli("train", "--method", "oracle", "--data", str(dataset), "--out", str(tmp_path / "x"))
    assert result.returncode == 2 and "needs no training" in result.stderr


def test_training_on_a_split_without_demonstrations_is_refused(dataset, tmp_path):
    result = run_cli(
        "train", "--method", "safediff", "--split", "test_seen", "--data", str(dataset), "--out", str(tmp_path / "x")
    )
    assert result.returncode == 2 and "holds no demonstrations" in result.stderr
    missing = run_cli(
        "train", "--method", "safediff", "--split", "proxy_train", "--data", str(dataset), "--out", str(tmp_path / "y")
    )
    assert missing.returncode == 2 and "generate the split first" in missing.stderr


def test_planner_returns_unit_quaternions(dataset, tmp_path):
    from safediff_core.policies import PlannerContext
    from safediff_core.policies.learned import LearnedPlanner
    from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
    from safediff_core.training import TrainConfig, train_planner

    train_planner(
        dataset, tmp_path / "run", "safediff", train_config=TrainConfig(epochs=1, rollout_episodes=0), progress=False
    )
    planner = LearnedPlanner.from_checkpoint(tmp_path / "run" / "best")
    env = DoorOpeningEnv(EnvConfig())
    obs, _ = env.reset(seed=0, options={"door_id": 3})
    planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
    plan = planner.plan(obs)
    env.close()
    assert plan.shape == (16, 7)
    assert np.allclose(np.linalg.norm(plan[:, 3:], axis=1), 1.0)


@pytest.mark.parametrize("method", ["safediff", "haptic_act"])
def test_a_batched_plan_is_each_planners_own_plan(dataset, tmp_path, method):
    """``plan_batch`` stacks episodes into one model call; each plan is what its planner alone returns
    (own noise, own ensemble history), up to batched rounding."""
    from safediff_core.models.baselines.haptic_act import HapticACTConfig
    from safediff_core.models.safediff import SafeDiffConfig
    from safediff_core.policies import PlannerContext
    from safediff_core.policies.learned import LearnedPlanner, plan_batch
    from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
    from safediff_core.training import TrainConfig, train_planner

    tiny = {
        "safediff": SafeDiffConfig(dims=(16, 32), image_channels=(8, 8, 8, 8), image_embed_dim=16, force_token_dim=16),
        "haptic_act": HapticACTConfig(model_dim=32, heads=2, encoder_layers=1, decoder_layers=1, cvae_layers=1),
    }[method]
    train_planner(
        dataset,
        tmp_path / "run",
        method,
        model_config=tiny,
        train_config=TrainConfig(epochs=1, batch_size=32, rollout_episodes=0),
        progress=False,
    )
    env = DoorOpeningEnv(EnvConfig())
    observations, contexts = [], []
    for seed, door in ((1, 3), (2, 50), (3, 10)):
        obs, _ = env.reset(seed=seed, options={"door_id": door})
        observations.append(obs)
        contexts.append(PlannerContext.of(env, np.random.default_rng(seed)))
    env.close()
    first = LearnedPlanner.from_checkpoint(tmp_path / "run" / "best")
    together = [first, first.replica(), first.replica()]
    alone = [LearnedPlanner.from_checkpoint(tmp_path / "run" / "best") for _ in range(3)]
    for planners in (together, alone):
        for planner, context in zip(planners, contexts, strict=True):
            planner.reset(PlannerContext(context.arc, context.goal_angle, np.random.default_rng(7)))
    for _ in range(2):  # twice: the second call exercises ACT's ensemble history
        batched = plan_batch(together, observations)
        single = [planner.plan(obs) for planner, obs in zip(alone, observations, strict=True)]
        for a, b in zip(batched, single, strict=True):
            assert np.allclose(a, b, atol=1e-5)
    if method == "haptic_act":  # and through evaluate: 3 scenarios on 2 lockstep environments
        from safediff_core.evaluation.config import EvalConfig
        from safediff_core.evaluation.evaluate import evaluate

        checkpoint = str(tmp_path / "run" / "best")
        config = EvalConfig(method=method, split="test_seen", episodes=3, checkpoint=checkpoint, batch=2)
        metrics, traces = evaluate(config, progress=False)
        assert metrics["episodes"] == 3 and "errors" not in metrics and traces["episode"].nunique() == 3


def test_lockstep_episodes_are_the_single_episodes(tmp_path):
    """The lockstep runner (5 scenarios on 3 environments, slots reused) gives exactly the episodes
    ``run_episode`` gives one at a time."""
    from safediff_core.policies import GeometricPlanner, run_episode
    from safediff_core.policies.rollout import run_episodes_lockstep
    from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
    from safediff_core.task.scenarios import scenario_set

    scenarios = scenario_set("test_unseen", 5)
    envs = [DoorOpeningEnv(EnvConfig(camera=None)) for _ in range(3)]
    try:
        lockstep = run_episodes_lockstep(envs, [GeometricPlanner(0.03) for _ in envs], scenarios)
        single = [
            run_episode(envs[0], GeometricPlanner(0.03), seed=s.seed, door_id=s.door_id, episode=s.index)
            for s in scenarios
        ]
    finally:
        for env in envs:
            env.close()
    for a, b in zip(lockstep, single, strict=True):
        assert a.trace.equals(b.trace)


def test_closed_loop_probe_replaces_one_part_of_the_policy(dataset, tmp_path):
    from safediff_core.studies.closed_loop_probe import Variant, closed_loop_probe, open_loop_errors
    from safediff_core.training import TrainConfig, train_planner

    train_planner(dataset, tmp_path / "run", train_config=TrainConfig(epochs=1, rollout_episodes=0), progress=False)
    variants = (
        Variant("as is"),
        Variant("oracle orientation", oracle_orientation=True),
        Variant("execute 4", execute=4),
    )
    table = closed_loop_probe(tmp_path / "run", "test_unseen", episodes=1, variants=variants).set_index("variant")
    assert list(table.index) == ["as is", "oracle orientation", "execute 4"]
    assert table.loc["oracle orientation", "orientation_err_deg"] < 1e-6 < table.loc["as is", "orientation_err_deg"]
    errors = open_loop_errors(tmp_path / "run" / "best", dataset, "train", episodes=[0])
    assert errors["windows"] > 10 and errors["orientation_err_deg"] > 0.0


def test_force_ablations_show_the_training_forces_and_v_ignores_force(dataset, tmp_path):
    from safediff_core.data.storage import read_episode_arrays
    from safediff_core.evaluation.config import EvalConfig
    from safediff_core.evaluation.evaluate import evaluate
    from safediff_core.evaluation.planners import make_planner
    from safediff_core.studies.force_use import force_sensitivity
    from safediff_core.training import TrainConfig, train_planner
    from safediff_core.training.recipes import diffusion_config_for_profile, model_config_for_profile

    for method in ("safediff", "safediff_v"):
        train_planner(
            dataset,
            tmp_path / method,
            method=method,
            model_config=model_config_for_profile("smoke", method),
            diffusion_config=diffusion_config_for_profile("smoke", method),
            train_config=TrainConfig(epochs=1, rollout_episodes=0),
            progress=False,
        )
    donors = read_episode_arrays(dataset / "train", "force_histories", 64)
    config = dict(
        method="safediff",
        split="test_unseen",
        episodes=1,
        checkpoint=str(tmp_path / "safediff"),
        regime=Regime(execute=2),
    )
    mean = make_planner(EvalConfig(**config, force_ablation="mean"))
    measured = np.ones((len(donors[0][0]), 3), dtype=np.float32)
    np.testing.assert_allclose(mean.replacement(measured), np.concatenate(donors).mean(axis=0), rtol=1e-6)
    assert not make_planner(EvalConfig(**config, force_ablation="zero")).replacement(measured).any()
    named = make_planner(EvalConfig(**config, force_ablation="mean", force_donors=str(dataset)))
    np.testing.assert_array_equal(named.replacement(measured), mean.replacement(measured))
    metrics, traces = evaluate(EvalConfig(**config, force_ablation="other"), progress=False)
    assert metrics["config"]["force_ablation"] == "other" and metrics["config"]["execute"] == 2
    assert len(traces) > 0
    v = force_sensitivity(tmp_path / "safediff_v", episodes=1)
    vt = force_sensitivity(tmp_path / "safediff", episodes=1)
    assert v["radial"]["median_mm_per_n"] == 0.0 and v["vertical"]["median_mm_per_n"] == 0.0
    assert vt["radial"]["q3"] - vt["radial"]["q1"] > 0.0 or vt["vertical"]["q3"] - vt["vertical"]["q1"] > 0.0


def test_evaluations_on_one_pool_are_each_what_it_gives_alone(dataset, tmp_path):
    """``evaluate_many`` runs a table's evaluations on one pool of two workers, their chunks
    interleaved (a learned planner in lockstep, the same one under the push, a reference planner):
    each result equals its evaluation alone, lands in its own folder, and is read back next time."""
    import pandas as pd

    from safediff_core.evaluation.config import EvalConfig
    from safediff_core.evaluation.evaluate import evaluate, evaluate_many
    from safediff_core.models.safediff import SafeDiffConfig
    from safediff_core.training import TrainConfig, train_planner

    tiny = SafeDiffConfig(dims=(16, 32), image_channels=(8, 8, 8, 8), image_embed_dim=16, force_token_dim=16)
    recipe = TrainConfig(epochs=1, batch_size=32, rollout_episodes=0)
    train_planner(dataset, tmp_path / "run", "safediff", model_config=tiny, train_config=recipe, progress=False)
    checkpoint = str(tmp_path / "run" / "best")
    learned = {"method": "safediff", "checkpoint": checkpoint, "batch": 2, "workers": 2}
    configs = {
        "learned": EvalConfig(split="test_unseen", episodes=3, **learned),
        "pushed": EvalConfig(split="test_seen", episodes=2, regime=Regime(disturbance=DEFAULT_KIND), **learned),
        "geometric": EvalConfig(method="geometric", split="test_unseen", episodes=3, workers=2),
    }
    jobs = {key: (config, tmp_path / "eval" / key) for key, config in configs.items()}
    together = evaluate_many(jobs, progress=False)
    assert list(together) == list(configs)
    for key, config in configs.items():
        metrics, traces = together[key]
        alone_metrics, alone_traces = evaluate(config, progress=False)
        pd.testing.assert_frame_equal(traces, alone_traces)
        as_text = [json.dumps(m, sort_keys=True, default=str) for m in (metrics, alone_metrics)]
        assert as_text[0] == as_text[1]
        assert json.loads((tmp_path / "eval" / key / "metrics.json").read_text())["episodes"] == config.episodes
    written = {key: (tmp_path / "eval" / key / "traces.parquet").stat().st_mtime_ns for key in configs}
    again = evaluate_many(jobs, progress=False)
    assert written == {key: (tmp_path / "eval" / key / "traces.parquet").stat().st_mtime_ns for key in configs}
    pd.testing.assert_frame_equal(again["pushed"][1], together["pushed"][1])

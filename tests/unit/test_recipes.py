"""The network each profile trains: the paper-size one everywhere but ``smoke``, whose small copy of
every architecture still computes a loss and plans; below ``paper`` the diffusion networks sample
with 2 DDIM steps, and SafeDiff plans with a one-pass student distilled from them."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from test_models import batch

from safediff_core.errors import ConfigError
from safediff_core.models.diffusion import DiffusionConfig
from safediff_core.models.registry import METHOD_SPECS, build_model, default_config
from safediff_core.studies.seed_study import StudyRun
from safediff_core.training import diffusion_config_for_profile, model_config_for_profile
from safediff_core.training.recipes import PROFILE_SAMPLE_STEPS


def parameter_count(model: torch.nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


@pytest.mark.parametrize("profile", ["quick", "full", "paper"])
def test_the_reproduction_profiles_train_each_methods_own_network(profile):
    for method in METHOD_SPECS:
        assert model_config_for_profile(profile, method) == default_config(method)
        diffusion = diffusion_config_for_profile(profile, method)
        if profile == "paper" or not METHOD_SPECS[method].diffusion:
            assert diffusion is None, "the paper's schedule and sampler, or a regressor's none"
        else:
            assert diffusion == DiffusionConfig(sample_steps=2), "the paper's schedule, 2 DDIM steps a plan"


@pytest.mark.parametrize("method", sorted(METHOD_SPECS))
def test_the_smoke_network_is_the_same_architecture_far_smaller(method):
    config = model_config_for_profile("smoke", method)
    default = default_config(method)
    assert (config.horizon, config.robot_state_dim, config.force_history, config.image_size) == (
        default.horizon,
        default.robot_state_dim,
        default.force_history,
        default.image_size,
    ), "smoke trains on the same windows and cameras as the other profiles"
    diffusion = diffusion_config_for_profile("smoke", method)
    if METHOD_SPECS[method].diffusion:
        assert diffusion.sample_steps == PROFILE_SAMPLE_STEPS["smoke"]
    else:
        assert diffusion is None, "a regressor has no sampler"
    small, full = build_model(method, config, diffusion), build_model(method, default)
    assert type(small) is type(full)
    assert parameter_count(small) * 20 < parameter_count(full)
    data = batch(b=2)
    data["image"] = torch.rand(2, 3, config.image_size, config.image_size)
    assert torch.isfinite(small.compute_loss(data))
    small.eval()
    with torch.no_grad():
        plan = small.sample(data["image"], data["state"], data["force_history"])
    assert plan.shape == (2, config.horizon, config.state_dim)


def test_an_unknown_profile_or_method_is_refused():
    with pytest.raises(ConfigError, match="unknown profile"):
        model_config_for_profile("tiny", "safediff")
    with pytest.raises(ConfigError, match="unknown learned method"):
        model_config_for_profile("smoke", "oracle")


def test_a_seed_study_trains_what_the_profile_trains_then_its_overrides():
    plain = StudyRun("safediff", 0)
    epsilon = StudyRun("safediff", 0, "eps", diffusion_overrides={"prediction_type": "epsilon"})
    assert plain.diffusion_config("quick") == diffusion_config_for_profile("quick", "safediff")
    assert epsilon.diffusion_config("quick") == DiffusionConfig(sample_steps=2, prediction_type="epsilon")
    assert epsilon.diffusion_config("paper") == DiffusionConfig(prediction_type="epsilon")
    assert StudyRun("shf", 0).diffusion_config("quick") is None
    assert plain.model_config("smoke") == model_config_for_profile("smoke", "safediff")
    wider = StudyRun("safediff", 0, "wide", model_overrides={"dims": [32, 64, 128]})
    assert wider.model_config("quick").dims == (32, 64, 128)


def test_a_dagger_round_continues_its_model_with_the_dagger_recipe(tmp_path):
    from pathlib import Path

    from safediff_core.task.profiles import get_profile
    from safediff_core.training import TrainingData, train_config_for_profile
    from safediff_core.training.runs import run_dir_for

    added = (Path("data/onpolicy"),)
    assert TrainingData(Path("data"), init_from=Path("bc"), add=added).dagger
    assert not TrainingData(Path("data"), add=added).dagger, "added data without a model to continue"
    assert not TrainingData(Path("data"), init_from=Path("bc")).dagger, "a fine-tune without on-policy data"
    assert train_config_for_profile("quick", dagger=True).epochs == get_profile("quick").dagger_epochs
    assert train_config_for_profile("quick").epochs == get_profile("quick").train_epochs
    (tmp_path / "bc" / "best").mkdir(parents=True)
    scratch = run_dir_for(tmp_path, "quick", "safediff", TrainingData(tmp_path / "data", add=added))
    continued = TrainingData(tmp_path / "data", init_from=tmp_path / "bc", add=added)
    warm = run_dir_for(tmp_path, "quick", "safediff", continued)
    assert scratch != warm


def test_a_run_on_a_preview_of_the_demonstrations_is_never_the_whole_splits_run(tmp_path):
    import json

    from safediff_core.task.profiles import get_profile
    from safediff_core.training.runs import run_dir_for

    record = tmp_path / "data" / "train" / "generation.json"
    record.parent.mkdir(parents=True)
    whole = get_profile("quick").train_episodes
    names = {}
    for held in (whole, 48):
        record.write_text(json.dumps({"split": "train", "episodes": held}))
        names[held] = run_dir_for(tmp_path, "quick", "safediff", tmp_path / "data").name
    record.unlink()
    assert names[whole] == run_dir_for(tmp_path, "quick", "safediff", tmp_path / "data").name, (
        "the whole split keeps the folder name it had before previews were told apart"
    )
    assert names[48] != names[whole]


def test_full_trains_quicks_recipe_from_three_seeds_on_more_scenarios():
    from safediff_core.task.profiles import get_profile
    from safediff_core.training import train_config_for_profile

    quick, full = get_profile("quick"), get_profile("full")
    assert train_config_for_profile("full") == train_config_for_profile("quick")
    assert full.train_episodes == quick.train_episodes
    assert full.eval_episodes > quick.eval_episodes
    assert len(full.train_seeds) == 3 and quick.train_seeds == (0,)


def test_the_rollout_regime_names_its_own_run_folders_and_the_default_keeps_the_old_ones(tmp_path):
    from safediff_core.errors import ConfigError
    from safediff_core.task.regime import Regime
    from safediff_core.training import TrainConfig
    from safediff_core.training.runs import run_dir_for

    data = tmp_path / "dataset-0000"
    default = run_dir_for(tmp_path, "quick", "safediff", data)
    assert run_dir_for(tmp_path, "quick", "safediff", data, 0, rollout_regime=Regime()) == default
    regimes = {
        run_dir_for(tmp_path, "quick", "safediff", data, 0, rollout_regime=Regime(execute=8)),
        run_dir_for(tmp_path, "quick", "safediff", data, 0, rollout_regime=Regime(disturbance="tool_lean")),
        run_dir_for(tmp_path, "quick", "safediff", data, 0, rollout_regime=Regime(grasp_shift_m=0.02)),
        run_dir_for(tmp_path, "quick", "safediff", data, 0, epochs=4),
    }
    assert len(regimes) == 4 and default not in regimes
    with pytest.raises(ConfigError, match="unknown disturbance kind"):
        TrainConfig(rollout_regime=Regime(disturbance="gust"))
    with pytest.raises(ConfigError, match="--execute"):
        TrainConfig(rollout_regime=Regime(execute=0))


def test_safediff_plans_with_a_student_distilled_from_the_network_it_trains():
    from safediff_core.training.recipes import STUDENT_DIMS, distils, planner_configs, student_configs

    for method in ("safediff", "safediff_v"):
        assert distils("quick", method) and distils("smoke", method) and not distils("paper", method)
        network, sampler = planner_configs("quick", method)
        teacher = model_config_for_profile("quick", method)
        assert network.dims == STUDENT_DIMS and teacher.dims == default_config(method).dims
        assert network.tactile == teacher.tactile, "V+T's student reads force, V's does not"
        assert sampler == DiffusionConfig(sampler="distilled", sample_steps=1, teacher_steps=2)
        assert parameter_count(build_model(method, network, sampler)) * 4 < parameter_count(build_model(method))
    assert not distils("quick", "unidoormanip"), "the UniDoorManip baseline keeps its authors' DDIM"
    assert planner_configs("quick", "unidoormanip") == (
        model_config_for_profile("quick", "unidoormanip"),
        diffusion_config_for_profile("quick", "unidoormanip"),
    )
    assert planner_configs("quick", "shf")[1] is None
    with pytest.raises(ConfigError, match="regressor"):
        student_configs("quick", "shf")


def test_a_teacher_is_selected_by_validation_loss_and_its_student_by_rollouts(tmp_path):
    """A teacher only labels its student's data: it trains the profile's recipe without validation
    rollouts, its run is named by that recipe, and the student, the planner that is evaluated, keeps
    the rollouts that select it. Methods that do not distil keep their recipe and their folder."""
    from safediff_core.training.recipes import teacher_recipe, train_config_for_profile
    from safediff_core.training.runs import run_dir_for, teacher_run_dir_for

    recipe = train_config_for_profile("quick")
    assert recipe.rollout_episodes == 40 and recipe.rollout_every == recipe.epochs == 2, "the last epoch only"
    teacher = teacher_recipe("quick", "safediff", recipe)
    assert teacher == dataclasses.replace(recipe, rollout_episodes=0, rollout_every=1)
    assert teacher_recipe("quick", "unidoormanip", recipe) == recipe
    assert teacher_recipe("paper", "safediff", recipe) == recipe, "paper plans with the DDIM network itself"
    data = tmp_path / "dataset-e78b1a11"
    assert teacher_run_dir_for(tmp_path, "quick", "safediff", data).name == "safediff-6b186703"
    assert teacher_run_dir_for(tmp_path, "quick", "safediff_v", data).name == "safediff_v-df10093d"
    student = run_dir_for(tmp_path, "quick", "safediff", data)
    assert student != teacher_run_dir_for(tmp_path, "quick", "safediff", data)
    assert run_dir_for(tmp_path, "quick", "unidoormanip", data) == teacher_run_dir_for(
        tmp_path, "quick", "unidoormanip", data
    )

"""Training loop behaviour: rollout-based checkpoint selection, resuming, refusing other settings."""

from __future__ import annotations

import csv
import json

import pytest
import torch
from safetensors.torch import load_file

from safediff_core.data.generate import GenerateConfig, generate
from safediff_core.models.safediff import SafeDiffConfig
from safediff_core.training import TrainConfig, TrainingData, train_config_for_profile, train_planner
from safediff_core.training import loop as training_loop

TINY = SafeDiffConfig(dims=(16, 32), image_channels=(8, 8, 8, 8), image_embed_dim=16, force_token_dim=16)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    generate(GenerateConfig(split="train", out=out, profile="smoke", episodes=4, episodes_per_shard=2), progress=False)
    return out


def test_rollout_score_is_logged_and_selects_the_checkpoint(dataset, tmp_path):
    config = TrainConfig(epochs=2, batch_size=32, lr=1e-3, rollout_episodes=1, val_fraction=0.25)
    report = train_planner(dataset, tmp_path / "run", model_config=TINY, train_config=config, progress=False)
    with (tmp_path / "run" / "train_log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    assert {"val_loss", "rollout_SuR", "rollout_AHF", "rollout_cost", "steps"} <= set(rows[0])
    assert all(float(r["rollout_AHF"]) > 0 for r in rows)
    best = json.loads((tmp_path / "run" / "best" / "config.json").read_text())
    assert best["selected_by"].startswith("lowest rollout cost")
    assert best["epoch"] == report["best"]["epoch"]
    assert float(rows[best["epoch"]]["rollout_cost"]) == min(float(r["rollout_cost"]) for r in rows)


def test_an_interrupted_run_resumes_to_the_same_weights(dataset, tmp_path, monkeypatch):
    config = TrainConfig(epochs=3, batch_size=32, lr=1e-3, rollout_episodes=0)
    train_planner(dataset, tmp_path / "whole", model_config=TINY, train_config=config, progress=False)

    real_save = training_loop._save_state
    calls = []

    def save_then_die(*args, **kwargs):
        real_save(*args, **kwargs)
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt  # the user stops the run after its first epoch

    monkeypatch.setattr(training_loop, "_save_state", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_planner(dataset, tmp_path / "cut", model_config=TINY, train_config=config, progress=False)
    report = train_planner(dataset, tmp_path / "cut", model_config=TINY, train_config=config, progress=False)
    assert [row["epoch"] for row in report["log"]] == [0, 1, 2]
    whole = load_file(str(tmp_path / "whole" / "last" / "model.safetensors"))
    cut = load_file(str(tmp_path / "cut" / "last" / "model.safetensors"))
    assert all(torch.equal(whole[k], cut[k]) for k in whole)


def test_a_resumed_run_refuses_a_dataset_that_changed(dataset, tmp_path, monkeypatch):
    """Episodes added between a kill and the rerun would refit the normaliser and reshuffle the
    train/validation split under a half-trained model: the rerun refuses, naming both digests."""
    import shutil

    from safediff_core.errors import SafeDiffError

    data = tmp_path / "data"
    shutil.copytree(dataset, data)
    config = TrainConfig(epochs=2, batch_size=32, lr=1e-3, rollout_episodes=0)

    def die(*args, **kwargs):
        raise KeyboardInterrupt

    real_save = training_loop._save_state
    monkeypatch.setattr(training_loop, "_save_state", lambda *a, **k: (real_save(*a, **k), die()))
    with pytest.raises(KeyboardInterrupt):
        train_planner(data, tmp_path / "run", model_config=TINY, train_config=config, progress=False)
    monkeypatch.setattr(training_loop, "_save_state", real_save)
    generate(GenerateConfig(split="train", out=data, profile="smoke", episodes=6, episodes_per_shard=2), progress=False)
    with pytest.raises(SafeDiffError, match=r"dataset changed since this run started .* -> "):
        train_planner(data, tmp_path / "run", model_config=TINY, train_config=config, progress=False)


def test_a_run_directory_of_other_settings_is_refused(dataset, tmp_path):
    config = TrainConfig(epochs=1, batch_size=32, rollout_episodes=0)
    train_planner(dataset, tmp_path / "run", model_config=TINY, train_config=config, progress=False)
    other = TrainConfig(epochs=1, batch_size=32, lr=5e-4, rollout_episodes=0)
    with pytest.raises(ValueError, match="other settings"):
        train_planner(dataset, tmp_path / "run", model_config=TINY, train_config=other, progress=False)


def test_profiles_pick_their_recipe():
    assert train_config_for_profile("paper").lr == 1e-4 and train_config_for_profile("paper").batch_size == 256
    quick = train_config_for_profile("quick", epochs=3)
    assert quick.lr_schedule == "cosine" and quick.epochs == 3 and quick.batch_size == 64


def test_cosine_schedule_warms_up_and_ends_near_zero():
    config = TrainConfig(lr_schedule="cosine", warmup_steps=10)
    factors = [training_loop._lr_factor(config, s, 100, 10) for s in range(100)]
    assert factors[0] == pytest.approx(0.1 * 1.0, rel=1e-3)
    assert max(factors) > 0.9 and factors[-1] < 1e-3


def test_fine_tuning_starts_from_the_checkpoint_and_keeps_its_normaliser(dataset, tmp_path):
    """``init_from`` is fine-tuning: at a vanishing learning rate the run ends where its init started."""
    from safediff_core.models.checkpoint import CheckpointError
    from safediff_core.models.normalizer import Normalizer

    config = TrainConfig(epochs=1, batch_size=32, lr=1e-3, rollout_episodes=0)
    train_planner(dataset, tmp_path / "pre", model_config=TINY, train_config=config, progress=False)
    frozen = TrainConfig(epochs=1, batch_size=32, lr=1e-12, rollout_episodes=0, ema_decay=0.9)
    tuned_data = TrainingData(dataset, fraction=0.5, init_from=tmp_path / "pre")
    report = train_planner(tuned_data, tmp_path / "ft", model_config=TINY, train_config=frozen, progress=False)
    assert report["log"][0]["steps"] >= 1
    pre = load_file(str(tmp_path / "pre" / "best" / "model.safetensors"))
    tuned = load_file(str(tmp_path / "ft" / "last" / "model.safetensors"))
    assert all(torch.allclose(pre[k], tuned[k], atol=1e-5) for k in pre)
    assert Normalizer.load(tmp_path / "ft" / "last" / "normalizer.json") == Normalizer.load(
        tmp_path / "pre" / "best" / "normalizer.json"
    )
    meta = json.loads((tmp_path / "ft" / "last" / "config.json").read_text())
    assert meta["fraction"] == 0.5 and meta["train_episodes"] + meta["val_episodes"] == 2
    assert meta["init_from"].endswith("pre/best")
    with pytest.raises(CheckpointError, match="holds a 'safediff' model, not 'shf'"):
        wrong = TrainingData(dataset, init_from=tmp_path / "pre")
        train_planner(wrong, tmp_path / "wrong", method="shf", train_config=frozen, progress=False)


def test_a_distilled_student_trains_against_its_teacher_in_the_teachers_units(dataset, tmp_path):
    """Distillation through the shared loop: the student keeps the teacher's normaliser, its
    checkpoint names the teacher and plans on its own; a teacher without a distilled sampler is refused."""
    import dataclasses

    from safediff_core.errors import ConfigError
    from safediff_core.models.checkpoint import load_checkpoint
    from safediff_core.models.diffusion import DiffusionConfig
    from safediff_core.models.normalizer import Normalizer

    config = TrainConfig(epochs=1, batch_size=32, lr=1e-3, rollout_episodes=0)
    train_planner(dataset, tmp_path / "teacher", model_config=TINY, train_config=config, progress=False)
    student_net = dataclasses.replace(TINY, dims=(8, 16))
    one_pass = DiffusionConfig(sampler="distilled", sample_steps=1)
    data = TrainingData(dataset, teacher=tmp_path / "teacher")
    rolled = dataclasses.replace(config, rollout_episodes=1)
    report = train_planner(data, tmp_path / "student", "safediff", student_net, rolled, one_pass, progress=False)
    assert report["log"][0]["rollout_AHF"] > 0  # its rollouts plan in one pass, without the teacher
    meta = json.loads((tmp_path / "student" / "best" / "config.json").read_text())
    assert meta["teacher"].endswith("teacher/best") and meta["diffusion_config"]["sampler"] == "distilled"
    assert Normalizer.load(tmp_path / "student" / "best" / "normalizer.json") == Normalizer.load(
        tmp_path / "teacher" / "best" / "normalizer.json"
    )
    assert load_checkpoint(tmp_path / "student")[0].model_config.dims == (8, 16)
    with pytest.raises(ConfigError, match="a teacher is for distillation"):
        train_planner(data, tmp_path / "wrong", "safediff", student_net, config, progress=False)


def test_rollouts_every_k_epochs_select_among_rolled_out_epochs(dataset, tmp_path):
    config = TrainConfig(epochs=3, batch_size=32, lr=1e-3, rollout_episodes=1, rollout_every=2, val_fraction=0.25)
    report = train_planner(dataset, tmp_path / "run", model_config=TINY, train_config=config, progress=False)
    rolled = [row["epoch"] for row in report["log"] if "rollout_SuR" in row]
    assert rolled == [1, 2], "every second epoch, and always the last"
    assert report["best"]["epoch"] in rolled
    with (tmp_path / "run" / "train_log.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 3
    from safediff_core.task.profiles import get_profile

    proxy = train_config_for_profile("quick", proxy=True)
    assert proxy.epochs == get_profile("quick").proxy_epochs and proxy.rollout_every == 5


def test_on_policy_data_are_the_models_own_states_labelled_by_the_oracle(dataset, tmp_path):
    """DAgger: the onpolicy split executes a trained model's plans and records the oracle's labels;
    ``add`` puts every one of its windows into training, none into validation."""
    from safediff_core.data.generate import checkpoint_digest
    from safediff_core.data.index import load_index
    from safediff_core.data.storage import read_shard

    config = TrainConfig(epochs=1, batch_size=32, rollout_episodes=0)
    train_planner(dataset, tmp_path / "model", model_config=TINY, train_config=config, progress=False)
    with pytest.raises(ValueError, match="--executor"):
        GenerateConfig(split="onpolicy", out=tmp_path / "bad", profile="smoke")
    with pytest.raises(ValueError, match="--executor"):
        GenerateConfig(split="train", out=tmp_path / "bad", profile="smoke", executor=tmp_path / "model")
    onpolicy = GenerateConfig(
        split="onpolicy", out=tmp_path / "onpolicy", profile="smoke", episodes=2, executor=tmp_path / "model"
    )
    generate(onpolicy, progress=False)
    shard = read_shard(next((tmp_path / "onpolicy" / "onpolicy").glob("shard_*.zarr")))
    # the executed targets are the model's, not the oracle's: an untrained-ish model is centimetres off
    assert float(abs(shard["offsets"]).max()) > 0.005
    # the label's first state is the oracle's target for that observation (executed target minus offset)
    assert shard["labels"][:, 0, :3] == pytest.approx(shard["actions"][:, :3] - shard["offsets"], abs=1e-5)
    aggregated = TrainingData(dataset, add=(tmp_path / "onpolicy" / "onpolicy",))
    added = train_planner(aggregated, tmp_path / "dagger", model_config=TINY, train_config=config, progress=False)
    alone = train_planner(dataset, tmp_path / "alone", model_config=TINY, train_config=config, progress=False)
    assert added["windows"] == alone["windows"] + int(load_index(tmp_path / "onpolicy", "onpolicy")["steps"].sum())
    # on-policy data belong to one model: another executor is another dataset
    assert checkpoint_digest(tmp_path / "dagger") != checkpoint_digest(tmp_path / "model")
    other = GenerateConfig(split="onpolicy", out=tmp_path, profile="smoke", episodes=2, executor=tmp_path / "dagger")
    assert other.fingerprint() != onpolicy.fingerprint()


def test_validation_rollouts_plan_as_evaluation_does(monkeypatch):
    """Checkpoint selection must roll out the policy that is evaluated: Haptic-ACT with its temporal
    ensembling (the rollouts once ran it without)."""
    import numpy as np

    from safediff_core.models.normalizer import Normalizer
    from safediff_core.models.registry import build_model
    from safediff_core.policies import rollout

    class Captured(Exception):
        pass

    planners = []

    def capture(envs, batch_planners, scenarios, **kwargs):
        planners.append(batch_planners[0])
        raise Captured

    monkeypatch.setattr(rollout, "run_episodes_lockstep", capture)
    rng = np.random.default_rng(0)
    normalizer = Normalizer.fit(rng.normal(size=(8, 27)), rng.normal(size=(8, 16, 7)), rng.normal(size=(8, 8, 3)))
    scorer = training_loop.RolloutScorer(episodes=1, seed=0)
    try:
        for method in ("haptic_act", "safediff"):
            model = build_model(method).eval()
            with pytest.raises(Captured):
                scorer.score(model, normalizer)
            assert planners[-1].ensemble_decay == getattr(model.model_config, "ensemble_decay", None)
    finally:
        scorer.close()
    assert planners[0].ensemble_decay is not None


def test_the_training_budget_costs_every_part_of_an_epoch(dataset):
    from safediff_core.perf.training_budget import budget_markdown, training_budget

    figures = training_budget(dataset, "smoke", methods=("shf",))
    row = figures["methods"]["shf"]
    assert row["step_ms"] > 0 and row["rollout_s"] > 0 and row["epoch_steps"] >= 1
    assert row["epoch_s"] == pytest.approx(row["epoch_train_s"] + row["val_loss_s"] + row["rollout_s"])
    markdown = budget_markdown({"figures": figures, "git_commit": "0" * 12, "machine": "test"})
    expected_min = (figures["epochs"] * row["epoch_s"] + figures["load_windows_s"]) / 60
    assert f"| shf | {row['step_ms']:.0f} |" in markdown and f"| {expected_min:.1f} |" in markdown


def test_a_profile_that_distils_trains_the_teacher_then_the_student_and_fine_tunes_both(dataset, tmp_path):
    """``train_for_profile`` at a distilling profile: the DDIM teacher, then the student from it; a
    fine-tune of the student fine-tunes its teacher and continues the student against the new one."""
    from safediff_core.training.runs import teacher_checkpoint, teacher_run_dir_for, train_for_profile

    student = train_for_profile(dataset, tmp_path, "smoke", "safediff", progress=False)
    teacher = teacher_checkpoint(student)
    assert teacher == teacher_run_dir_for(tmp_path, "smoke", "safediff", dataset) / "best"
    assert json.loads((student / "best" / "config.json").read_text())["diffusion_config"]["sampler"] == "distilled"
    assert json.loads((teacher / "config.json").read_text())["diffusion_config"]["sampler"] == "ddim"
    tuned = train_for_profile(TrainingData(dataset, init_from=student), tmp_path, "smoke", "safediff", progress=False)
    tuned_meta = json.loads((tuned / "best" / "config.json").read_text())
    assert tuned_meta["init_from"].endswith(f"{student.name}/best")
    tuned_teacher = json.loads((teacher_checkpoint(tuned) / "config.json").read_text())
    assert tuned_teacher["init_from"].endswith(f"{teacher.parent.name}/best")
    assert train_for_profile(dataset, tmp_path, "smoke", "safediff", progress=False) == student, "reused"

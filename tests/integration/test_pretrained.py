"""The shipped models: exported with int8 weights, loaded as float32, re-measured against what they
recorded; and every model committed under ``pretrained/`` does what its ``check.json`` says."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from safediff_core import shipping
from safediff_core.data.generate import GenerateConfig, generate
from safediff_core.models.checkpoint import load_checkpoint
from safediff_core.models.safediff import SafeDiffConfig
from safediff_core.models.weight_encoding import SCALE_SUFFIX, decode_state, encode_state
from safediff_core.shipping import check_deviations, check_pretrained, export_pretrained, shipped_run, source_run_name
from safediff_core.task.methods import learned_methods
from safediff_core.training import TrainConfig, train_planner
from safediff_core.training.real_proxy import RECIPES

TINY = SafeDiffConfig(dims=(16, 32), image_channels=(8, 8, 8, 8), image_embed_dim=16, force_token_dim=16)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A tiny SafeDiff trained for one epoch: a run folder like the notebooks'."""
    data = tmp_path_factory.mktemp("data")
    generate(GenerateConfig(split="train", out=data, profile="smoke", episodes=4, episodes_per_shard=2), progress=False)
    folder = tmp_path_factory.mktemp("run") / "safediff-tiny"
    config = TrainConfig(epochs=1, batch_size=32, lr=1e-3, rollout_episodes=0, val_fraction=0.25)
    train_planner(data, folder, "safediff", model_config=TINY, train_config=config, progress=False)
    return folder


@pytest.fixture(scope="module")
def shipped(run, tmp_path_factory):
    """``run`` shipped into a pretrained folder of its own."""
    root = tmp_path_factory.mktemp("pretrained")
    return export_pretrained(run, "safediff", "quick", seed=0, root=root)


def test_an_exported_model_is_stored_as_int8_and_loads_as_float32(run, shipped):
    root = shipped.parents[1]
    stored = load_file(str(shipped / "best" / "model.safetensors"))
    assert {t.dtype for t in stored.values()} == {torch.int8, torch.float32}
    assert any(name.endswith(SCALE_SUFFIX) for name in stored)
    original, _, _ = load_checkpoint(run / "best")
    model, _, meta = load_checkpoint(shipped / "best", expected_method="safediff")
    assert meta["weight_encoding"] == "int8" and meta["epoch"] == 0
    expected = decode_state(encode_state(original.state_dict(), "int8"), "int8")
    for (name, a), b in zip(original.state_dict().items(), model.state_dict().values(), strict=True):
        assert b.dtype == a.dtype, name
        assert torch.equal(b, expected[name]), name
    assert (shipped / "train_log.csv").read_text() == (run / "train_log.csv").read_text()
    assert json.loads((shipped / "provenance.json").read_text())["source_run"] == run.name
    assert source_run_name(shipped) == source_run_name(run) == run.name
    assert shipped_run("quick", "safediff", 0, root=root) == shipped
    assert shipped_run("quick", "safediff", 1, root=root) is None  # another training seed
    assert shipped_run("quick", "safediff_v", 0, root=root) is None
    assert check_pretrained("quick", "safediff", root=root) == []


def test_a_shipped_student_carries_its_teacher(run, tmp_path):
    """A distilled student ships with its DDIM teacher beside it, and names that copy: fine-tuning
    the shipped student (a fast-path DAgger round) fine-tunes the shipped teacher."""
    from safediff_core.models.diffusion import DiffusionConfig
    from safediff_core.training import TrainingData
    from safediff_core.training.runs import teacher_checkpoint

    data = Path(json.loads((run / "best" / "config.json").read_text())["dataset"])  # outside the root: whole
    student = tmp_path / "safediff-student"
    config = TrainConfig(epochs=1, batch_size=32, lr=1e-3, rollout_episodes=0, val_fraction=0.25)
    distilled = DiffusionConfig(sampler="distilled", sample_steps=1)
    train_planner(TrainingData(data, teacher=run), student, "safediff", TINY, config, distilled, progress=False)
    shipped_student = export_pretrained(student, "safediff", "quick", seed=0, root=tmp_path / "pretrained")
    assert teacher_checkpoint(shipped_student) == shipped_student / "teacher" / "best"
    teacher, _, meta = load_checkpoint(shipped_student / "teacher" / "best")
    assert meta["weight_encoding"] == "int8" and teacher.diffusion_config.sampler == "ddim"
    assert (shipped_student / "teacher" / "train_log.csv").read_text() == (run / "train_log.csv").read_text()


def test_a_refresh_skips_a_model_already_shipped_from_the_same_weights(run, shipped, tmp_path):
    root = shipped.parents[1]
    assert shipping._already_shipped("quick", "safediff", run, 0, root)
    assert not shipping._already_shipped("quick", "safediff_v", run, 0, root)  # nothing shipped under that name
    other = tmp_path / "quick" / "safediff"
    shutil.copytree(shipped, other)
    provenance = json.loads((other / "provenance.json").read_text())
    (other / "provenance.json").write_text(json.dumps({**provenance, "source_weights_sha256": "retrained"}))
    assert not shipping._already_shipped("quick", "safediff", run, 0, tmp_path)  # the run was trained again
    (other / "provenance.json").write_text(json.dumps({**provenance, "source_run": "safediff-othersampler"}))
    assert not shipping._already_shipped("quick", "safediff", run, 0, tmp_path), "same weights, another run"


def test_the_check_names_each_way_a_model_departs_from_its_record(shipped):
    recorded = json.loads((shipped / "check.json").read_text())
    changed = json.loads(json.dumps(recorded))
    changed["episodes"][0]["success"] = not changed["episodes"][0]["success"]
    changed["episodes"][1]["mean_harmful_N"] += 1.0
    problems = check_deviations(recorded, changed)
    assert len(problems) == 2
    assert "episode 0: success" in problems[0] and "mean_harmful_N" in problems[1]
    changed = json.loads(json.dumps(recorded))
    changed["episodes"][1]["max_harmful_N"] += 0.5 * shipping.CHECK_TOLERANCE_N
    assert check_deviations(recorded, changed) == []
    changed["config"]["episodes"] = 3
    assert "recorded on" in check_deviations(recorded, changed)[0]


def test_an_interrupted_export_leaves_the_shipped_model_as_it_was(run, shipped, monkeypatch):
    before = {p.name: p.read_bytes() for p in shipped.rglob("*") if p.is_file()}

    def die(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(shipping, "measure_check", die)
    with pytest.raises(KeyboardInterrupt):
        export_pretrained(run, "safediff", "quick", seed=0, root=shipped.parents[1])
    assert {p.name: p.read_bytes() for p in shipped.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in shipped.parent.iterdir()) == ["safediff"]  # no staging folder left


SHIPPED = (*learned_methods(), *(r.key for r in RECIPES if r.fraction > 0))
"""Every main-simulator planner and every real-proxy training of notebook 06."""


@pytest.mark.parametrize("name", SHIPPED)
def test_each_shipped_model_does_what_it_recorded(name):
    assert shipped_run("quick", name, 0) is not None, f"no shipped model {name!r}: run make reproduce"
    assert check_pretrained("quick", name) == []

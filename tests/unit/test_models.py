"""SafeDiff network: shapes, the tactile bypass, determinism, a tiny overfit, checkpoints."""

from __future__ import annotations

import json

import pytest
import torch

from safediff_core.models.checkpoint import CheckpointError, load_checkpoint, save_checkpoint, write_checksums
from safediff_core.models.diffusion import ConditionalDiffusion, DiffusionConfig
from safediff_core.models.normalizer import Normalizer
from safediff_core.models.safediff import SafeDiffConfig

TINY = {"dims": (8, 16), "image_size": 32, "image_embed_dim": 16, "step_embed_dim": 16, "force_token_dim": 16}


def batch(b: int = 3, k: int = 8, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        "image": torch.rand(b, 3, 32, 32, generator=g),
        "state": torch.randn(b, 27, generator=g),
        "force_history": torch.randn(b, k, 3, generator=g),
        "label": torch.rand(b, 16, 7, generator=g) * 2 - 1,
    }


def fit(model, data: dict[str, torch.Tensor], steps: int, lr: float) -> list[float]:
    """``steps`` AdamW steps on one batch; the loss of each step."""
    optimizer = torch.optim.AdamW(model.parameters(), lr=lr)
    losses = []
    for _ in range(steps):
        loss = model.compute_loss(data)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses


def normalizer() -> Normalizer:
    return Normalizer([0.0] * 27, [1.0] * 27, [0.0] * 7, [1.0] * 7, [10.0] * 3)


@pytest.mark.parametrize("tactile", [True, False])
def test_shapes_through_the_network(tactile):
    model = ConditionalDiffusion(SafeDiffConfig(tactile=tactile, **TINY))
    data = batch()
    conditions = model.net.encode_conditions(data["image"], data["state"], data["force_history"])
    assert conditions.global_cond.shape == (3, 16 + 27)
    assert (conditions.force_tokens is None) == (not tactile)
    out = model.net(data["label"], torch.tensor([0, 50, 99]), conditions)
    assert out.shape == (3, 16, 7)
    model.eval()
    assert model.sample(data["image"], data["state"], data["force_history"]).shape == (3, 16, 7)


def test_horizon_must_fit_the_levels():
    with pytest.raises(ValueError, match="multiple of 16"):
        SafeDiffConfig(horizon=20)


def test_v_only_ignores_force_and_vt_does_not():
    torch.manual_seed(0)
    data = batch()
    other_force = {**data, "force_history": data["force_history"] * 5 + 3}
    for tactile in (False, True):
        model = ConditionalDiffusion(SafeDiffConfig(tactile=tactile, **TINY)).eval()
        if tactile:  # zero-initialised cross-attention starts as a no-op; give it weights to test the path
            for module in model.net.decoder:
                torch.nn.init.normal_(module.cross.out.weight, std=0.1)
        outputs = []
        for d in (data, other_force):
            outputs.append(
                model.sample(d["image"], d["state"], d["force_history"], generator=torch.Generator().manual_seed(3))
            )
        same = torch.allclose(outputs[0], outputs[1])
        assert same == (not tactile)


def test_robot_state_parts_choose_what_the_network_reads():
    """Left-out parts (here the tool's orientation and the joint positions) cannot move the plan;
    the parts kept can, and an unknown part name is refused."""
    config = SafeDiffConfig(robot_state_parts=("position", "twist", "qd"), **TINY)
    assert config.robot_state_columns == [0, 1, 2, *range(7, 13), *range(20, 27)]
    model = ConditionalDiffusion(config).eval()
    data = batch()
    assert model.net.encode_conditions(data["image"], data["state"], data["force_history"]).global_cond.shape == (
        3,
        16 + 16,
    )
    left_out, kept = data["state"].clone(), data["state"].clone()
    left_out[:, 3:7] += 1.0
    left_out[:, 13:20] -= 2.0
    kept[:, 0:3] += 1.0

    def plan(state):
        return model.sample(data["image"], state, data["force_history"], generator=torch.Generator().manual_seed(3))

    assert torch.equal(plan(data["state"]), plan(left_out))
    assert not torch.allclose(plan(data["state"]), plan(kept))
    with pytest.raises(ValueError, match="robot_state_parts"):
        SafeDiffConfig(robot_state_parts=("position", "heading"))


def test_sampling_is_deterministic_for_a_seed():
    model = ConditionalDiffusion(SafeDiffConfig(**TINY)).eval()
    data = batch(1)
    draws = [
        model.sample(data["image"], data["state"], data["force_history"], generator=torch.Generator().manual_seed(s))
        for s in (7, 7, 8)
    ]
    assert torch.equal(draws[0], draws[1]) and not torch.equal(draws[0], draws[2])


def test_a_fixed_starting_noise_makes_sampling_a_function_of_the_observation():
    model = ConditionalDiffusion(SafeDiffConfig(**TINY)).eval()
    data = batch(1)
    noise = torch.randn(1, 16, 7, generator=torch.Generator().manual_seed(3))
    a = model.sample(
        data["image"],
        data["state"],
        data["force_history"],
        initial_noise=noise,
        generator=torch.Generator().manual_seed(1),
    )
    b = model.sample(
        data["image"],
        data["state"],
        data["force_history"],
        initial_noise=noise,
        generator=torch.Generator().manual_seed(2),
    )
    assert torch.equal(a, b)  # DDIM with eta = 0 uses no noise after its start
    with pytest.raises(ValueError, match="initial_noise has shape"):
        model.sample(data["image"], data["state"], data["force_history"], initial_noise=noise[:, :8])


@pytest.mark.parametrize(
    "diffusion",
    [DiffusionConfig(prediction_type="epsilon"), DiffusionConfig(), DiffusionConfig(sampler="flow", sample_steps=2)],
    ids=["ddim-epsilon", "ddim-sample", "flow"],
)
def test_tiny_model_overfits_a_tiny_batch(diffusion):
    torch.manual_seed(0)
    model = ConditionalDiffusion(SafeDiffConfig(**{**TINY, "dims": (16, 32)}), diffusion)
    data = batch(2)

    def sample_error() -> float:
        model.eval()
        plan = model.sample(
            data["image"], data["state"], data["force_history"], generator=torch.Generator().manual_seed(0)
        )
        model.train()
        return float(((plan - data["label"]) ** 2).mean())

    before = sample_error()
    losses = fit(model, data, steps=300, lr=1e-2)
    assert sum(losses[-30:]) / 30 < 0.5 * sum(losses[:30]) / 30
    assert sample_error() < 0.5 * before


def plans_from(model, data: dict, noise: torch.Tensor, **kwargs) -> torch.Tensor:
    return model.sample(data["image"], data["state"], data["force_history"], initial_noise=noise, **kwargs)


def test_a_distilled_student_learns_its_teachers_plans_in_one_pass(tmp_path):
    """Distillation: after training, the student's one pass from a noise lands near the teacher's
    two DDIM steps from the same noise, on the observations it trained on; its checkpoint plans the
    same without the teacher; it refuses more passes."""
    torch.manual_seed(0)
    teacher = ConditionalDiffusion(SafeDiffConfig(**TINY), DiffusionConfig(sample_steps=2))
    fit(teacher, batch(2), steps=100, lr=1e-2)
    student = ConditionalDiffusion(
        SafeDiffConfig(**{**TINY, "dims": (8, 8)}), DiffusionConfig(sampler="distilled", sample_steps=1)
    )
    with pytest.raises(ValueError, match="attach_teacher"):
        student.compute_loss(batch(2))
    student.attach_teacher(teacher)
    data, noise = batch(2), torch.randn(2, 16, 7, generator=torch.Generator().manual_seed(5))
    target = plans_from(teacher.eval(), data, noise)

    def gap() -> float:
        return float(((plans_from(student.eval(), data, noise) - target) ** 2).mean())

    before = gap()
    fit(student.train(), data, steps=300, lr=1e-2)
    assert gap() < 0.2 * before
    assert "_teacher" not in dict(student.named_modules()) and not any("teacher" in k for k in student.state_dict())
    save_checkpoint(tmp_path / "student", student, "safediff", normalizer())
    loaded = load_checkpoint(tmp_path / "student")[0]
    assert loaded.diffusion_config.sampler == "distilled" and not loaded._teacher
    assert torch.equal(plans_from(loaded, data, noise), plans_from(student, data, noise))
    with pytest.raises(ValueError, match="one pass, not 2"):
        plans_from(student, data, noise, steps=2)
    with pytest.raises(ValueError, match="learns from no teacher"):
        teacher.attach_teacher(teacher)


def test_sampler_settings_are_checked():
    with pytest.raises(ValueError, match="sampler must be one of"):
        DiffusionConfig(sampler="euler")
    with pytest.raises(ValueError, match="sample_steps must be 1"):
        DiffusionConfig(sampler="distilled", sample_steps=2)


def test_flow_sampling_is_a_function_of_the_starting_noise():
    """Euler integration adds no noise after its start, so a fixed start fixes the plan; more steps
    give another plan, each inside the normalised range."""
    model = ConditionalDiffusion(SafeDiffConfig(**TINY), DiffusionConfig(sampler="flow", sample_steps=2)).eval()
    data, noise = batch(1), torch.randn(1, 16, 7, generator=torch.Generator().manual_seed(3))
    one, two = plans_from(model, data, noise, steps=1), plans_from(model, data, noise)
    assert torch.equal(two, plans_from(model, data, noise, generator=torch.Generator().manual_seed(9)))
    assert not torch.equal(one, two) and float(two.abs().max()) <= 1.0


def test_checkpoint_round_trip_and_refusals(tmp_path):
    model = ConditionalDiffusion(SafeDiffConfig(**TINY)).eval()
    save_checkpoint(tmp_path / "run", model, "safediff", normalizer())
    loaded, norm, meta = load_checkpoint(tmp_path / "run", expected_method="safediff")
    assert norm == normalizer() and meta["method"] == "safediff"
    for key, value in model.state_dict().items():
        assert torch.equal(value, loaded.state_dict()[key])
    with pytest.raises(CheckpointError, match="not 'safediff_v'"):
        load_checkpoint(tmp_path / "run", expected_method="safediff_v")
    with pytest.raises(CheckpointError, match="trained with"):
        load_checkpoint(tmp_path / "run", expected_config=SafeDiffConfig(tactile=False, **TINY))
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    config["model_config"]["tactile"] = False  # a V config under the V+T method name
    reseal(tmp_path / "run", config)
    with pytest.raises(CheckpointError, match="contradicts method 'safediff'"):
        load_checkpoint(tmp_path / "run")
    config["model_config"]["tactile"], config["model_config"]["force_token_dim"] = True, 32  # other widths
    reseal(tmp_path / "run", config)
    with pytest.raises(CheckpointError, match="weights do not match"):
        load_checkpoint(tmp_path / "run")
    config["method"] = "haptic_act"  # a SafeDiff model under an ACT name: named as a mix-up, not a version
    reseal(tmp_path / "run", config)
    with pytest.raises(CheckpointError, match="the stored model config is a SafeDiffConfig: config.json's method"):
        load_checkpoint(tmp_path / "run")
    config["model_config"]["from_the_future"] = 1
    reseal(tmp_path / "run", config)
    with pytest.raises(CheckpointError, match="written by another safediff version"):
        load_checkpoint(tmp_path / "run")
    with pytest.raises(CheckpointError, match="not a safediff checkpoint"):
        load_checkpoint(tmp_path)
    save_checkpoint(tmp_path / "run", model, "safediff", normalizer())
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    config["weight_encoding"] = "int3"
    reseal(tmp_path / "run", config)
    with pytest.raises(CheckpointError, match="unknown weight encoding 'int3'"):
        load_checkpoint(tmp_path / "run")


def reseal(run, config: dict) -> None:
    """Write a deliberately edited ``config.json`` and its checksums again, so the loader's checks behind
    the checksum (method, config, encoding) are what the test meets."""
    (run / "config.json").write_text(json.dumps(config))
    write_checksums(run)


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        ("flip", r"model\.safetensors: its SHA-256 is not the one SHA256SUMS records"),
        ("truncate", r"model\.safetensors: its SHA-256 is not the one SHA256SUMS records"),
        ("weights_gone", r"model\.safetensors is missing"),
        ("normalizer_gone", r"normalizer\.json is missing"),
        ("normalizer_garbage", r"normalizer\.json: its SHA-256 is not the one SHA256SUMS records"),
        ("normalizer_number", r"normalizer\.json: its SHA-256 is not the one SHA256SUMS records"),
        ("normalizer_short", r"normalizer\.json holds 3 state ranges"),
        ("config_number", r"config\.json: its SHA-256 is not the one SHA256SUMS records"),
        ("config_garbage", r"config\.json is not valid JSON"),
        ("config_list", r"config\.json holds a list"),
        ("sums_gone", "SHA256SUMS is missing"),
        ("sums_flip", r"SHA-256 is not the one SHA256SUMS records"),
    ],
)
def test_a_damaged_checkpoint_is_refused_naming_the_file(tmp_path, damage, message):
    """Flipped bytes, truncation, missing files and garbage JSON: one CheckpointError naming the file."""
    save_checkpoint(tmp_path / "run", ConditionalDiffusion(SafeDiffConfig(**TINY)), "safediff", normalizer())
    weights, config = tmp_path / "run" / "model.safetensors", tmp_path / "run" / "config.json"
    data = bytearray(weights.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0xFF  # inside the tensor data: safetensors itself would load it
        weights.write_bytes(bytes(data))
    elif damage == "truncate":
        weights.write_bytes(bytes(data[: len(data) // 2]))
    elif damage == "weights_gone":
        weights.unlink()
    elif damage == "normalizer_gone":
        (tmp_path / "run" / "normalizer.json").unlink()
    elif damage == "normalizer_garbage":
        (tmp_path / "run" / "normalizer.json").write_text("{not json")
    elif damage in ("normalizer_number", "normalizer_short"):
        stored = json.loads((tmp_path / "run" / "normalizer.json").read_text())
        if damage == "normalizer_number":
            stored["label_max"][0] = stored["label_max"][0] + 0.5  # half a metre on one label range
        else:
            stored["state_min"], stored["state_max"] = stored["state_min"][:3], stored["state_max"][:3]
        (tmp_path / "run" / "normalizer.json").write_text(json.dumps(stored))
        if damage == "normalizer_short":
            write_checksums(tmp_path / "run")  # sealed as it is: the shape check names it
    elif damage == "config_number":
        stored = json.loads(config.read_text())
        stored["diffusion_config"]["sample_steps"] = 7
        config.write_text(json.dumps(stored))
    elif damage == "sums_gone":
        (tmp_path / "run" / "SHA256SUMS").unlink()
    elif damage == "sums_flip":
        sums = tmp_path / "run" / "SHA256SUMS"
        recorded = sums.read_text()  # another first hex digit: a "0" overwritten by "0" was no damage
        sums.write_text(("1" if recorded[0] == "0" else "0") + recorded[1:])
    elif damage == "config_garbage":
        config.write_text("{not json")
    elif damage == "config_list":
        config.write_text("[1, 2]")
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(tmp_path / "run")


def test_checkpoint_files_have_ordinary_permissions(tmp_path):
    save_checkpoint(tmp_path / "run", ConditionalDiffusion(SafeDiffConfig(**TINY)), "safediff", normalizer())
    modes = {p.name: p.stat().st_mode & 0o777 for p in (tmp_path / "run").iterdir()}
    assert len(set(modes.values())) == 1, modes


def test_temporal_conv_matches_torch_conv1d():
    from torch import nn

    from safediff_core.models.blocks import TemporalConv1d

    torch.manual_seed(0)
    for c_in, c_out, length, batch_size in ((7, 32, 16, 3), (64, 128, 4, 5), (256, 256, 1, 2)):
        fast = TemporalConv1d(c_in, c_out, 5)
        reference = nn.Conv1d(c_in, c_out, 5, padding=2)
        reference.load_state_dict(fast.state_dict())
        x = torch.randn(batch_size, c_in, length)
        assert torch.allclose(fast(x), reference(x), atol=1e-5)

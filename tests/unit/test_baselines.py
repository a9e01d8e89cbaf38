"""The baselines: shapes, what each reads, a tiny overfit, checkpoints, ensembling, the admittance planner."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import nominal_params
from test_models import batch, fit, normalizer

from safediff_core.models.baselines.haptic_act import HapticACTConfig
from safediff_core.models.baselines.shf import SHFConfig
from safediff_core.models.baselines.unidoormanip import UniDoorManipConfig
from safediff_core.models.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from safediff_core.models.registry import METHOD_SPECS, build_model
from safediff_core.policies import AdmittancePlanner, GeometricPlanner, PlannerContext, run_episode
from safediff_core.policies.admittance import fit_hinge
from safediff_core.policies.learned import LearnedPlanner

SMALL = {"image_size": 32, "image_channels": (8, 8, 8), "image_embed_dim": 16}
TINY_CONFIGS = {
    "unidoormanip": UniDoorManipConfig(dims=(16, 32), step_embed_dim=16, **SMALL),
    "shf": SHFConfig(model_dim=32, layers=1, dropout=0.0, **SMALL),
    "haptic_act": HapticACTConfig(
        model_dim=32, encoder_layers=1, decoder_layers=2, cvae_layers=1, latent_dim=8, dropout=0.0, **SMALL
    ),
}


def sample(model, data: dict[str, torch.Tensor]) -> torch.Tensor:
    if model.stochastic:
        return model.sample(
            data["image"], data["state"], data["force_history"], generator=torch.Generator().manual_seed(0)
        )
    return model.sample(data["image"], data["state"], data["force_history"])


def test_every_learned_method_is_registered():
    from safediff_core.task.methods import learned_methods

    assert set(METHOD_SPECS) == set(learned_methods())


@pytest.mark.parametrize("method", sorted(TINY_CONFIGS))
def test_shapes_and_loss(method):
    model = build_model(method, TINY_CONFIGS[method])
    data = batch()
    loss = model.compute_loss(data)
    assert loss.ndim == 0 and torch.isfinite(loss)
    assert sample(model.eval(), data).shape == (3, 16, 7)


def test_a_config_of_another_method_is_refused():
    with pytest.raises(ValueError, match="takes a HapticACTConfig"):
        build_model("haptic_act", TINY_CONFIGS["shf"])


@pytest.mark.parametrize("method, reads_force", [("unidoormanip", False), ("shf", True), ("haptic_act", True)])
def test_force_input_matters_exactly_where_it_should(method, reads_force):
    torch.manual_seed(0)
    model = build_model(method, TINY_CONFIGS[method]).eval()
    data = batch()
    other = {**data, "force_history": data["force_history"] * 5.0 + 1.0}
    changed = not torch.allclose(sample(model, data), sample(model, other))
    assert changed == reads_force


def test_regressors_are_deterministic():
    for method in ("shf", "haptic_act"):
        model = build_model(method, TINY_CONFIGS[method]).eval()
        data = batch()
        assert torch.equal(sample(model, data), sample(model, data))


def test_act_uses_every_decoder_layer():
    """The original ACT code returned the first decoder layer's output; ours must depend on the last."""
    torch.manual_seed(0)
    model = build_model("haptic_act", TINY_CONFIGS["haptic_act"]).eval()
    data = batch()
    before = sample(model, data)
    with torch.no_grad():
        for p in model.decoder.layers[-1].parameters():
            p.add_(0.5 * torch.randn_like(p))
    assert not torch.allclose(before, sample(model, data))


def smooth_batch(b: int = 2) -> dict[str, torch.Tensor]:
    """A batch whose plans are straight lines in time, as real plans nearly are (white-noise labels
    cannot pass the FiLM U-Net, which like Diffusion Policy's has no full-resolution skip)."""
    data = batch(b)
    g = torch.Generator().manual_seed(1)
    start, slope = torch.rand(b, 1, 7, generator=g) - 0.5, torch.rand(b, 1, 7, generator=g) - 0.5
    data["label"] = start + slope * torch.linspace(-1.0, 1.0, 16)[None, :, None]
    return data


@pytest.mark.parametrize("method", sorted(TINY_CONFIGS))
def test_tiny_model_overfits_a_tiny_batch(method):
    torch.manual_seed(0)
    model = build_model(method, TINY_CONFIGS[method])
    data = smooth_batch()

    def plan_error() -> float:
        model.eval()
        error = float(((sample(model, data) - data["label"]) ** 2).mean())
        model.train()
        return error

    before = plan_error()
    losses = fit(model, data, steps=300, lr=3e-3)
    assert sum(losses[-20:]) < 0.5 * sum(losses[:20])
    assert plan_error() < 0.5 * before


@pytest.mark.parametrize("method", sorted(TINY_CONFIGS))
def test_checkpoint_round_trip(tmp_path, method):
    model = build_model(method, TINY_CONFIGS[method]).eval()
    save_checkpoint(tmp_path / method, model, method, normalizer())
    loaded, _, meta = load_checkpoint(tmp_path / method, expected_method=method)
    assert type(loaded) is type(model) and loaded.model_config == model.model_config
    assert ("diffusion_config" in meta) == model.stochastic
    data = batch()
    assert torch.equal(sample(model, data), sample(loaded, data))
    other = "shf" if method != "shf" else "haptic_act"
    with pytest.raises(CheckpointError, match=f"not {other!r}"):
        load_checkpoint(tmp_path / method, expected_method=other)


class _ConstantVelocityModel(torch.nn.Module):
    """Plans that move 1 (normalised unit) per step from a start that grows by 1 per call."""

    stochastic = False

    def __init__(self) -> None:
        super().__init__()
        self.model_config = HapticACTConfig(**SMALL)
        self.calls = 0
        self.anchor = torch.nn.Parameter(torch.zeros(1))

    def sample(self, image, state, force_history):
        plan = torch.zeros(1, 16, 7)
        plan[0, :, 0] = self.calls * 10.0 + torch.arange(16.0)
        plan[0, :, 6] = 1.0
        self.calls += 1
        return plan


def test_temporal_ensembling_weights_overlapping_plans_oldest_first():
    from safediff_core.models.normalizer import Normalizer

    identity = Normalizer([0.0] * 27, [1.0] * 27, [-1.0] * 7, [1.0] * 7, [1.0] * 3)
    decay = 0.5
    planner = LearnedPlanner(_ConstantVelocityModel(), identity, ensemble_decay=decay)
    planner.reset(PlannerContext(arc=None, goal_angle=0.0, rng=np.random.default_rng(0)))
    obs = {
        "image": np.zeros((32, 32, 3), np.uint8),
        "state": np.r_[np.zeros(6), 1.0, np.zeros(20)].astype(np.float32),
        "force_history": np.zeros((8, 3), np.float32),
    }
    firsts = [planner.plan(obs)[0, 0] for _ in range(3)]
    raw = [
        identity.unnormalize_label(np.array([[c * 10.0 + j, 0, 0, 0, 0, 0, 1.0] for j in range(16)]), obs["state"])
        for c in range(3)
    ]
    candidates = np.array([raw[0][2, 0], raw[1][1, 0], raw[2][0, 0]])  # oldest first
    weights = np.exp(-decay * np.arange(3))
    assert firsts[2] == pytest.approx(weights @ candidates / weights.sum())
    assert firsts[0] == pytest.approx(raw[0][0, 0])


def test_hinge_fit_recovers_the_circle_and_leans_on_the_prior_as_told():
    centre, radius = np.array([0.3, -0.2]), 0.6
    angles = np.linspace(0.0, 0.5, 12)  # 30 cm of arc
    points = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    prior = centre + np.array([0.03, 0.0])
    assert np.linalg.norm(fit_hinge(points, prior, prior_weight=0.0) - centre) < 1e-9
    weak = np.linalg.norm(fit_hinge(points, prior, prior_weight=1e-3) - centre)
    strong = np.linalg.norm(fit_hinge(points, prior, prior_weight=1.0) - centre)
    assert weak < 0.9 * 0.03 and strong > weak


def test_admittance_relieves_what_the_geometric_planner_presses(env):
    params = nominal_params()
    geometric = run_episode(env, GeometricPlanner(hinge_error_m=0.03), seed=0, params=params).trace
    adaptive = run_episode(env, AdmittancePlanner(hinge_error_m=0.03), seed=0, params=params).trace
    assert geometric.harmful_force.max() > 15.0
    assert adaptive.harmful_force.mean() < 0.5 * geometric.harmful_force.mean()
    assert adaptive.door_angle_deg.max() > 30.0

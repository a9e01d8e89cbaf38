"""The traced denoiser: the eager network's plans to float rounding, for every diffusion planner and
batch size, and refusals where tracing cannot stand in for the network."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_models import TINY, batch, normalizer

from safediff_core.errors import ConfigError
from safediff_core.models.baselines.unidoormanip import UniDoorManipConfig
from safediff_core.models.diffusion import ConditionalDiffusion, DiffusionConfig
from safediff_core.models.registry import build_model
from safediff_core.models.safediff import SafeDiffConfig
from safediff_core.models.traced import TracedDenoiser
from safediff_core.policies.learned import LearnedPlanner
from safediff_core.training import model_config_for_profile

NETWORKS = {
    "V+T": SafeDiffConfig(**TINY),
    "V": SafeDiffConfig(tactile=False, **TINY),
    "UniDoorManip": UniDoorManipConfig(dims=(8, 16), image_size=32, image_embed_dim=16, step_embed_dim=16),
}


SAMPLERS = {
    "ddim": DiffusionConfig(sample_steps=4),
    "flow": DiffusionConfig(sampler="flow", sample_steps=2),
    "distilled": DiffusionConfig(sampler="distilled", sample_steps=1),
}


@pytest.mark.parametrize("sampler", sorted(SAMPLERS))
@pytest.mark.parametrize("name", sorted(NETWORKS))
def test_traced_sampling_matches_the_eager_network(name, sampler):
    torch.manual_seed(0)
    model = ConditionalDiffusion(NETWORKS[name], SAMPLERS[sampler]).eval()
    denoiser = TracedDenoiser(model.net)
    for b in (1, 3):  # one graph per batch size, the first traced on first use
        data = batch(b=b)
        noise = torch.randn(b, 16, 7, generator=torch.Generator().manual_seed(b))
        inputs = (data["image"], data["state"], data["force_history"])
        eager = model.sample(*inputs, initial_noise=noise)
        traced = model.sample(*inputs, initial_noise=noise, denoiser=denoiser)
        assert torch.allclose(traced, eager, atol=5e-5), (traced - eager).abs().max()
        assert not torch.equal(traced, torch.zeros_like(traced))
    assert len(denoiser._graphs) == len(denoiser._encoders) == 2


def test_a_traced_planner_plans_what_the_eager_one_does():
    torch.manual_seed(0)
    model = ConditionalDiffusion(SafeDiffConfig(**TINY), DiffusionConfig(sample_steps=2)).eval()
    planner = LearnedPlanner(model, normalizer())
    fast = planner.traced()
    assert fast.denoiser is not None and planner.denoiser is None
    planner._noise = fast._noise = torch.randn(1, 16, 7, generator=torch.Generator().manual_seed(0))
    data = batch(b=1)
    obs = {
        "image": (data["image"][0].numpy().transpose(1, 2, 0) * 255).astype(np.uint8),
        "state": data["state"][0].numpy(),
        "force_history": data["force_history"][0].numpy(),
    }
    np.testing.assert_allclose(fast.plan(obs), planner.plan(obs), atol=1e-5)
    assert fast.replica().denoiser is fast.denoiser, "replicas share the traced graphs"


def test_tracing_refuses_what_it_cannot_stand_in_for():
    model = ConditionalDiffusion(SafeDiffConfig(**TINY)).eval()
    data = batch(b=1)
    with pytest.raises(ValueError, match="attention"):
        model.sample(
            data["image"], data["state"], data["force_history"], keep_attention=True, denoiser=TracedDenoiser(model.net)
        )
    regressor = build_model("shf", model_config_for_profile("smoke", "shf")).eval()
    with pytest.raises(ConfigError, match="not a diffusion planner"):
        LearnedPlanner(regressor, normalizer()).traced()

"""Diffusion training and sampling around a planning network, with ``diffusers`` schedulers.

DDPM for training (``squaredcos_cap_v2``, 100 steps) and DDIM for sampling (the paper's 10 steps by default;
the profiles below ``paper`` plan with 2, ``training.recipes.PROFILE_SAMPLE_STEPS``),
the schedulers of Diffusion Policy and LeRobot; nothing here hand-writes a schedule. Everything works
in normalised units; the policy maps to and from metres and quaternions.

The network predicts the **clean plan** ``x_0`` from the noisy one (``prediction_type="sample"``),
not the noise ``epsilon`` (Diffusion Policy's default; ``"epsilon"`` stays one setting away). At the
few thousand optimiser steps a CPU affords, the epsilon parameterisation left V+T's closed loop at
45% / 15.2 N on 40 unseen doors (seed 0, 3 epochs) and the sample one reached 90% / 5.05 N with
everything else equal (``benchmarks/results/recipe_study.md``). DDIM recovers the plan as
``x_0 = (x_t - sqrt(1 - abar_t) eps) / sqrt(abar_t)``, which multiplies the noise estimate's error
by ``1 / sqrt(abar_t)`` (7 at t = 90, 2000 at t = 99, before ``clip_sample`` bounds it), whereas
predicting ``x_0`` makes every step a direct regression of the plan.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from safediff_core.errors import ConfigError
from safediff_core.models.common import PlanIOConfig


@dataclass(frozen=True)
class DiffusionConfig:
    """The noise schedule and the sampler."""

    train_steps: int = 100
    beta_schedule: str = "squaredcos_cap_v2"
    sample_steps: int = 10
    """DDIM steps at planning time."""
    prediction_type: str = "sample"
    """What the network predicts: ``"sample"`` (the clean plan) or ``"epsilon"`` (the noise)."""

    def __post_init__(self) -> None:
        if not 0 < self.sample_steps <= self.train_steps:
            raise ConfigError(f"sample_steps must lie in 1..{self.train_steps}, got {self.sample_steps}")
        if self.prediction_type not in ("epsilon", "sample"):
            raise ConfigError(f"prediction_type must be 'epsilon' or 'sample', got {self.prediction_type!r}")


class ConditionalDiffusion(nn.Module):
    """``compute_loss`` for training and ``sample`` for planning; owns the network and schedulers.

    The network comes from ``model_config.build_net()``: SafeDiff's VMM/TCM U-Net or the
    UniDoorManip-style FiLM U-Net. Both take ``encode_conditions(image, state, force)`` once per plan
    and ``net(noisy, step, conditions)`` per denoising step.
    """

    stochastic = True
    """Plans depend on a starting noise (the policy draws one per episode)."""

    def __init__(self, model_config: PlanIOConfig, diffusion_config: DiffusionConfig | None = None) -> None:
        super().__init__()
        from diffusers import DDIMScheduler, DDPMScheduler

        self.model_config = model_config
        self.diffusion_config = diffusion_config or DiffusionConfig()
        schedule = {
            "num_train_timesteps": self.diffusion_config.train_steps,
            "beta_schedule": self.diffusion_config.beta_schedule,
            "prediction_type": self.diffusion_config.prediction_type,
            "clip_sample": True,
        }
        self.train_scheduler = DDPMScheduler(**schedule)
        self.sample_scheduler = DDIMScheduler(**schedule, set_alpha_to_one=True)
        self.net = model_config.build_net()

    def compute_loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """MSE between the true and the predicted noise (or clean plan), on a batch of normalised windows."""
        label = batch["label"]  # (B, L, D)
        noise = torch.randn_like(label)
        steps = torch.randint(0, self.diffusion_config.train_steps, (label.shape[0],), device=label.device)
        noisy = self.train_scheduler.add_noise(label, noise, steps)
        conditions = self.net.encode_conditions(batch["image"], batch["state"], batch["force_history"])
        target = noise if self.diffusion_config.prediction_type == "epsilon" else label
        return F.mse_loss(self.net(noisy, steps, conditions), target)

    @torch.no_grad()
    def sample(
        self,
        image: torch.Tensor,
        state: torch.Tensor,
        force_history: torch.Tensor,
        generator: torch.Generator | None = None,
        steps: int | None = None,
        keep_attention: bool = False,
        return_intermediates: bool = False,
        initial_noise: torch.Tensor | None = None,
        denoiser: Callable[..., torch.Tensor] | None = None,
    ) -> torch.Tensor | tuple[torch.Tensor, list[torch.Tensor]]:
        """Denoise from Gaussian noise to normalised plans, (B, L, D).

        DDIM with ``eta = 0`` is deterministic given its starting noise; ``initial_noise`` (B, L, D)
        fixes that start (the receding-horizon policy reuses one draw per episode), else it is drawn
        from ``generator``. ``denoiser`` stands in for the network at every step (a
        :class:`~safediff_core.models.traced.TracedDenoiser` of it); the conditions are encoded eagerly.
        """
        conditions = self.net.encode_conditions(image, state, force_history)
        b = image.shape[0]
        shape = (b, self.model_config.horizon, self.model_config.state_dim)
        if initial_noise is not None and tuple(initial_noise.shape) != shape:
            raise ValueError(f"initial_noise has shape {tuple(initial_noise.shape)}, expected {shape}")
        x = initial_noise if initial_noise is not None else torch.randn(shape, generator=generator, device=image.device)
        scheduler = self.sample_scheduler
        scheduler.set_timesteps(steps or self.diffusion_config.sample_steps)
        intermediates = [x]
        net = denoiser or self.net
        for t in scheduler.timesteps:
            output = net(x, t.expand(b).to(image.device), conditions, keep_attention=keep_attention)
            x = scheduler.step(output, t, x, generator=generator).prev_sample
            intermediates.append(x)
        return (x, intermediates) if return_intermediates else x

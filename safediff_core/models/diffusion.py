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

Three samplers (``DiffusionConfig.sampler``), each a way to spend fewer network passes per plan:

* ``"ddim"``: the DDPM-trained network sampled with ``sample_steps`` DDIM steps.
* ``"flow"``: flow matching (rectified flow, Lipman et al. 2023, Liu et al. 2023), trained from
  scratch: ``x_s = (1 - s) z + s x_1`` on the straight line from the noise ``z`` to the plan
  ``x_1``, the network regressing its velocity ``x_1 - z``; planning integrates
  ``dx/ds = v(x, s)`` with ``sample_steps`` Euler steps from ``s = 0``.
* ``"distilled"``: one network pass from the starting noise to the plan, trained to reproduce a
  teacher's DDIM plan from the same noise (knowledge distillation of an iterative sampler, Luhman
  and Luhman 2021; OneDP and Consistency Policy are its refinements). With ``eta = 0`` the teacher's
  plan is a deterministic function of (noise, observation), so the student has one function to
  learn, and it may be smaller than its teacher. The teacher is attached for training only
  (:meth:`ConditionalDiffusion.attach_teacher`); a student's checkpoint plans on its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from safediff_core.errors import ConfigError
from safediff_core.models.common import PlanIOConfig
from safediff_core.utils.fingerprint import added_field


@dataclass(frozen=True)
class DiffusionConfig:
    """The noise schedule and the sampler."""

    train_steps: int = 100
    beta_schedule: str = "squaredcos_cap_v2"
    sample_steps: int = 10
    """DDIM steps at planning time."""
    prediction_type: str = "sample"
    """What a ``"ddim"`` network predicts: ``"sample"`` (the clean plan) or ``"epsilon"`` (the noise)."""
    sampler: str = added_field("ddim")
    """One of :data:`SAMPLERS` (the module docstring): how the network is trained and sampled."""
    teacher_steps: int = added_field(2)
    """``"distilled"``: the DDIM steps of the teacher plans the student learns."""

    def __post_init__(self) -> None:
        if not 0 < self.sample_steps <= self.train_steps:
            raise ConfigError(f"sample_steps must lie in 1..{self.train_steps}, got {self.sample_steps}")
        if self.prediction_type not in ("epsilon", "sample"):
            raise ConfigError(f"prediction_type must be 'epsilon' or 'sample', got {self.prediction_type!r}")
        if self.sampler not in SAMPLERS:
            raise ConfigError(f"sampler must be one of {list(SAMPLERS)}, got {self.sampler!r}")
        if self.sampler == "distilled" and self.sample_steps != 1:
            raise ConfigError(f"a distilled sampler plans in one pass: sample_steps must be 1, got {self.sample_steps}")
        if not 0 < self.teacher_steps <= self.train_steps:
            raise ConfigError(f"teacher_steps must lie in 1..{self.train_steps}, got {self.teacher_steps}")


SAMPLERS = ("ddim", "flow", "distilled")
"""The samplers of :class:`DiffusionConfig` (the module docstring says what each is)."""


class ConditionalDiffusion(nn.Module):
    """``compute_loss`` for training and ``sample`` for planning; owns the network and schedulers.

    The network comes from ``model_config.build_net()``: SafeDiff's VMM/TCM U-Net or the
    UniDoorManip-style FiLM U-Net. Both take ``encode_conditions(image, state, force)`` once per plan
    and ``net(noisy, step, conditions)`` per network pass; the sampler (``DiffusionConfig.sampler``)
    decides what the step input and the output mean.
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
        self._teacher: tuple[ConditionalDiffusion, ...] = ()  # a tuple, so that it is no submodule

    def attach_teacher(self, teacher: ConditionalDiffusion) -> None:
        """The DDIM model whose plans a ``"distilled"`` student learns (training only: it is neither a
        submodule nor saved, and a student plans without it). The student trains its own encoders:
        taking over the teacher's, frozen, halved its training time but put V just outside the
        non-inferiority margin against DDIM-2 (``benchmarks/results/samplers_*_frozen_encoders.md``)."""
        if self.diffusion_config.sampler != "distilled":
            raise ConfigError(f"a {self.diffusion_config.sampler!r} sampler learns from no teacher")
        if teacher.diffusion_config.sampler != "ddim" or teacher.model_config.horizon != self.model_config.horizon:
            raise ConfigError("a teacher must be a DDIM model planning the student's horizon")
        self._teacher = (teacher.eval().requires_grad_(False),)

    @property
    def _one_step_timestep(self) -> int:
        """The step input of a distilled pass: the DDIM's first (pure-noise) step, where the teacher starts."""
        return self.diffusion_config.train_steps - 1

    def teacher_plans(self, batch: dict[str, torch.Tensor], noise: torch.Tensor) -> torch.Tensor:
        """The attached teacher's DDIM plans (``teacher_steps``) from ``noise`` for a batch's observations:
        what a distilled student learns to plan in one pass."""
        if not self._teacher:
            raise ConfigError("a distilled model trains against a teacher: attach_teacher() first")
        inputs = (batch["image"], batch["state"], batch["force_history"])
        return self._teacher[0].sample(*inputs, steps=self.diffusion_config.teacher_steps, initial_noise=noise)

    def compute_loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """The sampler's regression on a batch of normalised windows: the noise or clean plan (DDIM),
        the velocity (flow), or the teacher's plan from the same noise (distilled; a batch may bring
        its ``noise`` and ``teacher_plan``, computed once per window by the training loop, else the
        teacher plans here)."""
        label = batch["label"]  # (B, L, D)
        noise = torch.randn_like(label)
        b, sampler = label.shape[0], self.diffusion_config.sampler
        conditions = self.net.encode_conditions(batch["image"], batch["state"], batch["force_history"])
        if sampler == "flow":
            s = torch.rand(b, device=label.device)
            along = (1.0 - s)[:, None, None] * noise + s[:, None, None] * label
            return F.mse_loss(self.net(along, s * self.diffusion_config.train_steps, conditions), label - noise)
        if sampler == "distilled":
            if "teacher_plan" not in batch:
                batch = {**batch, "noise": noise, "teacher_plan": self.teacher_plans(batch, noise)}
            steps = torch.full((b,), self._one_step_timestep, device=label.device)
            return F.mse_loss(self.net(batch["noise"], steps, conditions), batch["teacher_plan"])
        steps = torch.randint(0, self.diffusion_config.train_steps, (b,), device=label.device)
        noisy = self.train_scheduler.add_noise(label, noise, steps)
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
        """Normalised plans (B, L, D) from Gaussian noise, by the configured sampler.

        Each sampler is deterministic given its starting noise (DDIM with ``eta = 0``, Euler, one
        pass); ``initial_noise`` (B, L, D) fixes that start (the receding-horizon policy reuses one
        draw per episode), else it is drawn from ``generator``. ``steps`` overrides ``sample_steps``
        (DDIM or Euler steps; a distilled model has one pass). ``denoiser`` stands in for the network
        at every pass and, when it has one, for its ``encode_conditions`` (a
        :class:`~safediff_core.models.traced.TracedDenoiser` of it has both).
        """
        net = denoiser or self.net
        conditions = getattr(net, "encode_conditions", self.net.encode_conditions)(image, state, force_history)
        b = image.shape[0]
        shape = (b, self.model_config.horizon, self.model_config.state_dim)
        if initial_noise is not None and tuple(initial_noise.shape) != shape:
            raise ValueError(f"initial_noise has shape {tuple(initial_noise.shape)}, expected {shape}")
        x = initial_noise if initial_noise is not None else torch.randn(shape, generator=generator, device=image.device)
        sampler, steps = self.diffusion_config.sampler, steps or self.diffusion_config.sample_steps
        if sampler == "distilled" and steps != 1:
            raise ConfigError(f"a distilled model plans in one pass, not {steps}")

        def call(x_in: torch.Tensor, step: float | torch.Tensor) -> torch.Tensor:
            timestep = step.expand(b) if torch.is_tensor(step) else torch.full((b,), step)
            return net(x_in, timestep.to(image.device), conditions, keep_attention=keep_attention)

        intermediates = [x]
        if sampler == "ddim":
            scheduler = self.sample_scheduler
            scheduler.set_timesteps(steps)
            for t in scheduler.timesteps:
                x = scheduler.step(call(x, t), t, x, generator=generator).prev_sample
                intermediates.append(x)
        elif sampler == "flow":
            for k in range(steps):
                x = x + call(x, k / steps * self.diffusion_config.train_steps) / steps
                intermediates.append(x)
            x = intermediates[-1] = x.clamp(-1.0, 1.0)  # the plan's normalised range, as DDIM clips
        else:
            x = call(x, float(self._one_step_timestep)).clamp(-1.0, 1.0)
            intermediates.append(x)
        return (x, intermediates) if return_intermediates else x

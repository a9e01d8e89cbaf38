"""What one plan costs: the median wall time of a planner's sampling at batch 1.

A diffusion planner's latency is its sampling step count times one network pass, eager or through the
frozen TorchScript denoiser; the studies that trade steps or samplers against success (``studies.ddim_steps``,
``studies.samplers``) read it here, beside the networks it times.
"""

from __future__ import annotations

from pathlib import Path

import torch

from safediff_core.models.checkpoint import load_checkpoint
from safediff_core.models.traced import TracedDenoiser
from safediff_core.utils.measurement import median_ms
from safediff_core.utils.threads import torch_threads


def plan_latency_ms(checkpoint: Path, steps: int, plans: int = 30, threads: int = 2, traced: bool = False) -> float:
    """Median time of one plan at batch 1 (``steps`` DDIM steps, ``threads`` torch threads), ms; with
    ``traced``, through the frozen TorchScript denoiser (:mod:`safediff_core.models.traced`)."""
    model, _, _ = load_checkpoint(Path(checkpoint))
    return model_latency_ms(model, steps, plans, threads, traced)


def model_latency_ms(model, steps: int, plans: int = 30, threads: int = 2, traced: bool = False) -> float:
    """:func:`plan_latency_ms` of a loaded model."""
    config = model.model_config
    generator = torch.Generator().manual_seed(0)
    image = torch.rand(1, 3, config.image_size, config.image_size, generator=generator)
    state = torch.randn(1, config.robot_state_dim, generator=generator)
    force = torch.randn(1, config.force_history, 3, generator=generator)
    denoiser = TracedDenoiser(model.net) if traced else None
    with torch_threads(threads):
        return median_ms(lambda: model.sample(image, state, force, steps=steps, denoiser=denoiser), plans, warmup=True)

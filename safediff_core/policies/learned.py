"""The learned planners inside the shared receding-horizon loop: plan from (image, state, force)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from safediff_core.models.checkpoint import load_checkpoint
from safediff_core.policies.planners import PlannerContext


class DiffusionPlanner:
    """Samples L states from a trained SafeDiff checkpoint (V+T or V) at every call.

    Observations are normalised with the checkpoint's own normaliser; the plan is mapped back to
    metres and unit quaternions (renormalised after sampling, on the hemisphere of the current pose).
    The denoising noise comes from a generator seeded per episode, so a rollout is reproducible.
    """

    def __init__(
        self, run_dir: Path, method: str | None = None, sample_steps: int | None = None, threads: int = 2
    ) -> None:
        torch.set_num_threads(threads)
        self.model, self.normalizer, self.meta = load_checkpoint(run_dir, expected_method=method)
        self.horizon = self.model.model_config.horizon
        self.sample_steps = sample_steps
        self._generator = torch.Generator().manual_seed(0)

    def reset(self, context: PlannerContext) -> None:
        self._generator = torch.Generator().manual_seed(int(context.rng.integers(2**31 - 1)))

    def _tensors(self, obs: dict[str, np.ndarray]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        n = self.normalizer
        image = torch.from_numpy(obs["image"].transpose(2, 0, 1).astype(np.float32) / 255.0)[None]
        state = torch.from_numpy(n.normalize_state(obs["state"]))[None]
        force = torch.from_numpy(n.normalize_force(obs["force_history"]))[None]
        return image, state, force

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if "image" not in obs:
            raise ValueError("a learned planner needs camera images: evaluate with a camera-equipped environment")
        image, state, force = self._tensors(obs)
        normalised = self.model.sample(image, state, force, generator=self._generator, steps=self.sample_steps)
        plan = self.normalizer.unnormalize_label(normalised[0].numpy(), obs["state"]).astype(np.float64)  # (L, 7)
        quats = plan[:, 3:]
        quats /= np.linalg.norm(quats, axis=1, keepdims=True)
        quats *= np.where(quats @ obs["state"][3:7] < 0.0, -1.0, 1.0)[:, None]
        return plan

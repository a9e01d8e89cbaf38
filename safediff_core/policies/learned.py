"""The learned planners inside the shared receding-horizon loop: plan from (image, state, force)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from safediff_core.data.windows import Normalizer
from safediff_core.models.checkpoint import load_checkpoint
from safediff_core.models.diffusion import ConditionalDiffusion
from safediff_core.policies.planners import PlannerContext


class DiffusionPlanner:
    """Samples L states from a SafeDiff model (V+T or V) at every call.

    Observations are normalised with the model's own normaliser; the plan is mapped back to metres
    and unit quaternions (renormalised after sampling, on the hemisphere of the current pose).
    One starting noise is drawn per episode (from the episode's seed) and reused at every replan:
    DDIM (eta = 0) is then a deterministic, smooth function of the observation, so consecutive plans
    agree. With a fresh draw per plan the first planned state jumped by 5-15 mm from tick to tick and
    the impedance controller turned the jumps into force spikes (quick profile, 12 unseen scenarios:
    AHF 29.7 N with fresh noise, 17.9 N with one draw per episode; averaging the overlapping plans
    ACT-style was worse, 39 N, because older plans are off the arc by the time they are executed).
    Built from a checkpoint folder (:meth:`from_checkpoint`) or, during training, from the live model.
    """

    def __init__(self, model: ConditionalDiffusion, normalizer: Normalizer, sample_steps: int | None = None) -> None:
        self.model = model.eval()
        self.normalizer = normalizer
        self.horizon = model.model_config.horizon
        self.sample_steps = sample_steps
        self._generator = torch.Generator().manual_seed(0)

    @classmethod
    def from_checkpoint(
        cls, run_dir: Path, method: str | None = None, sample_steps: int | None = None, threads: int = 2
    ) -> DiffusionPlanner:
        """Load ``run_dir`` (refused if it holds another method) and plan with ``threads`` CPU threads."""
        torch.set_num_threads(threads)
        model, normalizer, _ = load_checkpoint(run_dir, expected_method=method)
        return cls(model, normalizer, sample_steps)

    def reset(self, context: PlannerContext) -> None:
        self._generator = torch.Generator().manual_seed(int(context.rng.integers(2**31 - 1)))
        shape = (1, self.horizon, self.model.model_config.state_dim)
        self._noise = torch.randn(shape, generator=self._generator).to(next(self.model.parameters()).device)

    def _tensors(self, obs: dict[str, np.ndarray]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        n = self.normalizer
        device = next(self.model.parameters()).device
        image = torch.from_numpy(obs["image"].transpose(2, 0, 1).astype(np.float32) / 255.0)[None]
        state = torch.from_numpy(n.normalize_state(obs["state"]))[None]
        force = torch.from_numpy(n.normalize_force(obs["force_history"]))[None]
        return image.to(device), state.to(device), force.to(device)

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if "image" not in obs:
            raise ValueError("a learned planner needs camera images: evaluate with a camera-equipped environment")
        image, state, force = self._tensors(obs)
        normalised = self.model.sample(
            image, state, force, generator=self._generator, steps=self.sample_steps, initial_noise=self._noise
        )
        plan = self.normalizer.unnormalize_label(normalised[0].cpu().numpy(), obs["state"]).astype(np.float64)
        quats = plan[:, 3:]
        quats /= np.linalg.norm(quats, axis=1, keepdims=True)
        quats *= np.where(quats @ obs["state"][3:7] < 0.0, -1.0, 1.0)[:, None]
        return plan  # (L, 7)

"""The learned planners inside the shared receding-horizon loop: plan from (image, state, force)."""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn

from safediff_core.errors import ConfigError
from safediff_core.models.checkpoint import load_checkpoint
from safediff_core.models.normalizer import Normalizer
from safediff_core.models.traced import TracedDenoiser
from safediff_core.policies.planners import PlannerContext


class LearnedPlanner:
    """Plans L states with any learned method (see :mod:`safediff_core.models.registry`) at every call.

    Observations are normalised with the model's own normaliser; the plan is mapped back to metres
    and unit quaternions (renormalised, on the hemisphere of the current pose).

    Diffusion methods: one starting noise is drawn per episode (from the episode's seed) and reused
    at every replan. DDIM (eta = 0) is then a deterministic, smooth function of the observation, so
    consecutive plans agree. With a fresh draw per plan the first planned state jumped from tick to
    tick and the impedance controller turned the jumps into force spikes ("Start noise per episode"
    in ``benchmarks/results/design_decisions.md``).

    ``ensemble_decay`` (Haptic-ACT's temporal ensembling; None = off): the executed first state is
    the weighted mean of what every still-overlapping plan (the newest included) said about this
    tick; ordered oldest first, the ``j``-th weighs ``exp(-ensemble_decay * j)``, as in ACT.
    Averaging overlapping SafeDiff plans this way was worse (same record), so only ACT, whose method
    it is, uses it.
    """

    def __init__(
        self,
        model: nn.Module,
        normalizer: Normalizer,
        sample_steps: int | None = None,
        ensemble_decay: float | None = None,
    ) -> None:
        diffusion = getattr(model, "diffusion_config", None)
        if diffusion is not None and diffusion.sampler == "distilled" and sample_steps not in (None, 1):
            raise ConfigError(f"a distilled model plans in one pass: sample_steps {sample_steps} is not for it")
        self.model = model.eval()
        self.normalizer = normalizer
        self.horizon = model.model_config.horizon
        self.sample_steps = sample_steps
        self.ensemble_decay = ensemble_decay
        self._generator = torch.Generator().manual_seed(0)
        self._noise: torch.Tensor | None = None
        self._history: deque[np.ndarray] = deque(maxlen=self.horizon)
        self.denoiser: TracedDenoiser | None = None
        """The traced denoiser plans go through (:meth:`traced`); ``None``: the eager network."""

    @classmethod
    def from_checkpoint(
        cls, run_dir: Path, method: str | None = None, sample_steps: int | None = None
    ) -> LearnedPlanner:
        """Load ``run_dir`` (refused if it holds another method). Loading sets no torch state: the
        caller chooses the threads its plans run on (``utils.threads``).

        Haptic-ACT checkpoints plan with their configured temporal ensembling.
        """
        model, normalizer, _ = load_checkpoint(run_dir, expected_method=method)
        return cls.for_model(model, normalizer, sample_steps)

    @classmethod
    def for_model(cls, model: nn.Module, normalizer: Normalizer, sample_steps: int | None = None) -> LearnedPlanner:
        """The planner a model is evaluated with: Haptic-ACT with its configured temporal ensembling.
        Training's validation rollouts use this too, so the checkpoint is chosen on the policy that
        is evaluated (they once ran ACT without its ensembling)."""
        return cls(model, normalizer, sample_steps, ensemble_decay=getattr(model.model_config, "ensemble_decay", None))

    def reset(self, context: PlannerContext) -> None:
        self._history.clear()
        if not self.model.stochastic:
            return
        self._generator = torch.Generator().manual_seed(int(context.rng.integers(2**31 - 1)))
        shape = (1, self.horizon, self.model.model_config.state_dim)
        self._noise = torch.randn(shape, generator=self._generator).to(next(self.model.parameters()).device)

    @property
    def initial_noise(self) -> torch.Tensor | None:
        """This episode's starting noise (1, L, D), drawn at :meth:`reset` (``None`` for a regressor):
        a plan is a deterministic function of the observation and this draw."""
        return self._noise

    def model_inputs(self, obs: dict[str, np.ndarray]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The observation as the model reads it: (image (1, 3, H, W) in [0, 1], normalised state,
        normalised force history)."""
        n = self.normalizer
        device = next(self.model.parameters()).device
        image = torch.from_numpy(obs["image"].transpose(2, 0, 1).astype(np.float32) / 255.0)[None]
        state = torch.from_numpy(n.normalize_state(obs["state"]))[None]
        force = torch.from_numpy(n.normalize_force(obs["force_history"]))[None]
        return image.to(device), state.to(device), force.to(device)

    def replica(self) -> LearnedPlanner:
        """A planner of its own episode state (noise, ensemble history) sharing this one's model, for
        :func:`plan_batch`."""
        twin = LearnedPlanner(self.model, self.normalizer, self.sample_steps, self.ensemble_decay)
        twin.denoiser = self.denoiser
        return twin

    def traced(self) -> LearnedPlanner:
        """This planner with its diffusion network's denoiser traced and frozen
        (:mod:`safediff_core.models.traced`): the same plans to float rounding, a faster pass at batch
        1. For deployment; evaluations plan with the eager network, whose results repeat bit for bit."""
        if not self.model.stochastic:
            raise ConfigError(f"{type(self.model).__name__} is not a diffusion planner: only a denoiser is traced")
        twin = self.replica()
        twin.denoiser = TracedDenoiser(self.model.net)
        return twin

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return plan_batch([self], [obs])[0]

    def _finish(self, normalised: np.ndarray, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Normalised plan (L, D) -> metres and unit quaternions, ensembled for ACT."""
        plan = self.normalizer.unnormalize_label(normalised, obs["state"]).astype(np.float64)
        plan[:, 3:] = _unit_quaternions(plan[:, 3:], obs["state"][3:7])
        if self.ensemble_decay is not None:
            plan = self._ensembled(plan, obs["state"][3:7])
        return plan  # (L, 7)

    def _ensembled(self, plan: np.ndarray, current_quat: np.ndarray) -> np.ndarray:
        """Replace the plan's first state by the temporal ensemble over the overlapping plans."""
        self._history.append(plan)
        n = len(self._history)
        # the plan made k calls ago predicted this tick at its index k; oldest first, as in ACT
        candidates = np.stack([self._history[i][n - 1 - i] for i in range(n)])
        weights = np.exp(-self.ensemble_decay * np.arange(n))
        weights /= weights.sum()
        fused = plan.copy()
        fused[0, :3] = weights @ candidates[:, :3]
        fused[0, 3:] = _unit_quaternions((weights @ candidates[:, 3:])[None], current_quat)[0]
        return fused


def plan_batch(planners: Sequence[LearnedPlanner], observations: Sequence[dict]) -> list[np.ndarray]:
    """Plan for several episodes with one model call: the observations are stacked into one batch.

    Every planner must share one model (:meth:`LearnedPlanner.replica`); each keeps its own starting
    noise and ensemble history, so a plan is what that planner alone would return, up to the last
    bits of batched arithmetic.
    """
    model = planners[0].model
    if any(p.model is not model for p in planners):
        raise ValueError("plan_batch needs planners that share one model (use LearnedPlanner.replica)")
    for obs in observations:
        if "image" not in obs:
            raise ConfigError("a learned planner needs camera images: evaluate with a camera-equipped environment")
    tensors = [p.model_inputs(obs) for p, obs in zip(planners, observations, strict=True)]
    image, state, force = (torch.cat(parts) for parts in zip(*tensors, strict=True))
    if model.stochastic:
        noise = torch.cat([p.initial_noise for p in planners])
        normalised = model.sample(
            image, state, force, steps=planners[0].sample_steps, initial_noise=noise, denoiser=planners[0].denoiser
        )
    else:
        normalised = model.sample(image, state, force)
    batch = normalised.cpu().numpy()
    return [p._finish(batch[i], obs) for i, (p, obs) in enumerate(zip(planners, observations, strict=True))]


def _unit_quaternions(quats: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) on the hemisphere of ``reference``."""
    quats = quats / np.linalg.norm(quats, axis=1, keepdims=True)
    return quats * np.where(quats @ reference < 0.0, -1.0, 1.0)[:, None]

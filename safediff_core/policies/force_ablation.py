"""Does a planner use its force input? The same network with the measured force replaced.

"V+T uses force" is a claim about the closed loop, so it is tested there: the same checkpoint on the
same scenarios, with the force history it is shown replaced by something that carries no information
about this episode, while image and state stay real. Three replacements:

* ``mean``: the training set's mean force history (one (K, 3) array): in distribution in size, blind
  to the episode;
* ``other``: another training episode's force history at the same tick (a donor drawn per episode
  from the scenario's seed): a real force sequence, from another door and another grasp;
* ``zero``: raw zeros. A held, pulled handle never reads zero, so this is out of distribution; it is
  reported, but a planner is not judged by it.

If the ablated planner scores like the intact one, the force input is not what its results rest on;
if it falls back to the vision-only model, the gain is the force's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.policies.learned import LearnedPlanner
from safediff_core.policies.planners import PlannerContext

FORCE_ABLATIONS = ("mean", "other", "zero")
"""What the force history is replaced by (see the module docstring)."""

DONOR_EPISODES = 64
"""Training episodes read for the donors and the mean: enough for donors that differ from episode
to episode, a few seconds to read."""


@dataclass(frozen=True)
class ForceDonors:
    """Force histories of training episodes that stand in for the measured ones."""

    mean: np.ndarray
    """(K, 3): the mean force history over every tick of the donor episodes."""
    episodes: tuple[np.ndarray, ...]
    """Each (T, K, 3): one episode's force history per tick."""

    @classmethod
    def of(cls, histories: list[np.ndarray]) -> ForceDonors:
        """Donors from per-episode force histories (each (T, K, 3)), e.g. a dataset's
        (``data.storage.read_episode_arrays``)."""
        if not histories:
            raise ConfigError("a force ablation needs at least one donor episode")
        episodes = tuple(np.asarray(h, dtype=np.float32) for h in histories)
        return cls(mean=np.concatenate(episodes).mean(axis=0), episodes=episodes)


class ForceAblatedPlanner(LearnedPlanner):
    """A :class:`LearnedPlanner` shown a replacement force history (``kind`` in :data:`FORCE_ABLATIONS`).

    ``execute``: planned states executed per plan, so that an ``other`` donor is read at the tick the
    episode is at (one plan per ``execute`` ticks).
    """

    def __init__(self, base: LearnedPlanner, kind: str, donors: ForceDonors | None, execute: int = 1) -> None:
        super().__init__(base.model, base.normalizer, base.sample_steps, base.ensemble_decay)
        self.denoiser = base.denoiser
        if kind not in FORCE_ABLATIONS:
            raise ConfigError(f"unknown force ablation {kind!r}: choose one of {', '.join(FORCE_ABLATIONS)}")
        if kind != "zero" and donors is None:
            raise ConfigError(f"force ablation {kind!r} needs the training set's forces (ForceDonors)")
        self.kind, self.donors, self.execute = kind, donors, execute
        self._donor: np.ndarray | None = None
        self._plans = 0

    def replica(self) -> ForceAblatedPlanner:
        return ForceAblatedPlanner(self, self.kind, self.donors, self.execute)

    def reset(self, context: PlannerContext) -> None:
        super().reset(context)  # draws the start noise first, as the intact planner does
        self._plans = 0
        if self.kind == "other":
            self._donor = self.donors.episodes[int(context.rng.integers(len(self.donors.episodes)))]

    def replacement(self, measured: np.ndarray) -> np.ndarray:
        """The force history shown instead of ``measured`` (K, 3) at this plan."""
        if self.kind == "zero":
            return np.zeros_like(measured)
        if self.kind == "mean":
            return self.donors.mean.astype(measured.dtype)
        tick = min(self._plans * self.execute, len(self._donor) - 1)
        return self._donor[tick].astype(measured.dtype)

    def model_inputs(self, obs):
        shown = {**obs, "force_history": self.replacement(np.asarray(obs["force_history"]))}
        self._plans += 1
        return super().model_inputs(shown)

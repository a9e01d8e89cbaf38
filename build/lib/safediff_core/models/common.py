"""What every planning network shares: the shapes of its inputs and outputs, and encoded conditions."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from safediff_core.errors import ConfigError

ROBOT_STATE_PARTS: dict[str, slice] = {
    "position": slice(0, 3),
    "orientation": slice(3, 7),
    "twist": slice(7, 13),
    "q": slice(13, 20),
    "qd": slice(20, 27),
}
"""The parts of the 27-D robot state (the environment's ``state`` observation), by name."""


@dataclass(frozen=True)
class PlanIOConfig:
    """Inputs and outputs common to every learned method, so that all of them read the same windows.

    Method configs extend it with their own architecture fields.
    """

    horizon: int = 16
    """L: planned states per sample."""
    state_dim: int = 7
    """D: tool position 3 + quaternion 4."""
    robot_state_dim: int = 27
    """EE pose 7 + EE twist 6 + joint positions 7 + joint velocities 7."""
    robot_state_parts: tuple[str, ...] = tuple(ROBOT_STATE_PARTS)
    """The parts of the robot state the network reads (:data:`ROBOT_STATE_PARTS`); the paper's model
    reads all 27 values. Leaving out ``orientation`` and ``q`` (which fix the tool's orientation by
    forward kinematics) removes the copycat channel through which a closed loop's heading error feeds
    back into the next plan (see :mod:`safediff_core.studies.closed_loop_probe`)."""
    force_history: int = 8
    """K: force readings per window (one token each for the methods that read force)."""
    image_size: int = 64
    image_channels: tuple[int, ...] = (16, 32, 64, 64)
    """Channels of the image encoder's stride-2 convolutions (each halves the resolution). Four times
    cheaper than (32, 64, 128, 128) and no worse on the quick dataset (plans 15 vs 17 mm off after
    the same 4 minutes of training)."""
    image_embed_dim: int = 128

    def __post_init__(self) -> None:
        if self.horizon < 1 or self.force_history < 1:
            raise ConfigError(f"horizon and force_history must be >= 1, got {self.horizon}, {self.force_history}")
        unknown = sorted(set(self.robot_state_parts) - set(ROBOT_STATE_PARTS))
        if unknown or not self.robot_state_parts:
            raise ConfigError(
                f"robot_state_parts must be a non-empty subset of {list(ROBOT_STATE_PARTS)}, "
                f"got {list(self.robot_state_parts)}"
            )

    @property
    def robot_state_columns(self) -> list[int]:
        """Indices of the robot state's values the network reads, in the state's order."""
        return [
            i
            for name, part in ROBOT_STATE_PARTS.items()
            if name in self.robot_state_parts
            for i in range(self.robot_state_dim)[part]
        ]


@dataclass
class Conditions:
    """Encoded conditions of a diffusion network, computed once per plan and reused at every denoising step."""

    global_cond: torch.Tensor  # (B, cond_dim)
    force_tokens: torch.Tensor | None  # (B, K, force_token_dim), None for methods without force

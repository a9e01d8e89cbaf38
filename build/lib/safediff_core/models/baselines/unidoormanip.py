"""UniDoorManip-style baseline: a vision(+state)-conditioned diffusion trajectory generator, no force.

UniDoorManip (Li et al. 2024) generates door-opening trajectories with a conditional diffusion model
from vision. Its code is tied to Isaac Gym, so we rebuild the generator the way Diffusion Policy
(Chi et al. 2023) builds one: a 1-D temporal U-Net whose residual blocks are all FiLM-modulated by
the observation (image features and robot state) together with the diffusion step, with no attention
and no force input. As we read Diffusion Policy's ``ConditionalUnet1D``, its decoder concatenates one
skip fewer than its encoder stores, so the full-resolution features never reach the output; a
version built that way did not even halve its loss on our tiny overfit test in 300 steps (epsilon
prediction must carry the input's white noise through at full resolution), so here every level's
skip is used. The levels mirror SafeDiff's, and it trains and samples with exactly SafeDiff's
schedulers (DDPM / DDIM), so the comparison isolates the network: SafeDiff (V) adds self-attention
and the VMM/TCM split, SafeDiff (V+T) adds touch.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from safediff_core.errors import ConfigError
from safediff_core.models.blocks import Conv1dBlock, FiLM, ImageEncoder, SinusoidalEmbedding
from safediff_core.models.common import Conditions, PlanIOConfig


@dataclass(frozen=True)
class UniDoorManipConfig(PlanIOConfig):
    """The FiLM U-Net; levels and widths match SafeDiff's for a like-for-like comparison."""

    dims: tuple[int, ...] = (32, 64, 128, 256)
    """Channels per level; each level halves the horizon."""
    step_embed_dim: int = 64

    def __post_init__(self) -> None:
        super().__post_init__()
        levels = 2 ** len(self.dims)
        if self.horizon % levels:
            raise ConfigError(f"UniDoorManipConfig.horizon must be a multiple of {levels}, got {self.horizon}")

    @property
    def cond_dim(self) -> int:
        """FiLM condition: diffusion step, image features and robot state."""
        return self.step_embed_dim + self.image_embed_dim + self.robot_state_dim

    def build_net(self) -> FiLMUNet1d:
        return FiLMUNet1d(self)


class FiLMResidualBlock1d(nn.Module):
    """Diffusion Policy's conditional residual block: conv, FiLM(condition), conv, plus a skip."""

    def __init__(self, c_in: int, c_out: int, cond_dim: int) -> None:
        super().__init__()
        self.first = Conv1dBlock(c_in, c_out)
        self.film = FiLM(cond_dim, c_out)
        self.second = Conv1dBlock(c_out, c_out)
        self.skip = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:  # (B, C, L), (B, cond_dim)
        return self.second(self.film(self.first(x), cond)) + self.skip(x)


class FiLMUNet1d(nn.Module):
    """The denoiser: (noisy states (B, L, D), step (B,), conditions) -> the clean plan or the noise
    (``DiffusionConfig.prediction_type``), (B, L, D)."""

    def __init__(self, config: UniDoorManipConfig) -> None:
        super().__init__()
        self.config = config
        e = config.step_embed_dim
        self.step_embedding = nn.Sequential(SinusoidalEmbedding(e), nn.Linear(e, 4 * e), nn.Mish(), nn.Linear(4 * e, e))
        self.image_encoder = ImageEncoder(config.image_size, config.image_embed_dim, config.image_channels)
        cond, dims = config.cond_dim, config.dims
        channels = (config.state_dim, *dims)
        self.down = nn.ModuleList(
            nn.ModuleList(
                [
                    FiLMResidualBlock1d(c_in, c_out, cond),
                    FiLMResidualBlock1d(c_out, c_out, cond),
                    nn.Conv1d(c_out, c_out, 3, stride=2, padding=1),
                ]
            )
            for c_in, c_out in zip(channels[:-1], channels[1:], strict=True)
        )
        self.middle = nn.ModuleList([FiLMResidualBlock1d(dims[-1], dims[-1], cond) for _ in range(2)])
        ups = (dims[-1], *reversed(dims))  # input channels of each decoder level, then its output
        self.up = nn.ModuleList(
            nn.ModuleList(
                [
                    nn.ConvTranspose1d(c_in, c_out, 4, stride=2, padding=1),
                    FiLMResidualBlock1d(2 * c_out, c_out, cond),
                    FiLMResidualBlock1d(c_out, c_out, cond),
                ]
            )
            for c_in, c_out in zip(ups[:-1], ups[1:], strict=True)
        )
        self.head = nn.Sequential(Conv1dBlock(dims[0], dims[0]), nn.Conv1d(dims[0], config.state_dim, 1))

    def encode_conditions(
        self, image: torch.Tensor, robot_state: torch.Tensor, force_history: torch.Tensor
    ) -> Conditions:
        """The force history is accepted (every method reads the same windows) and ignored."""
        return Conditions(torch.cat([self.image_encoder(image), robot_state], dim=-1), None)

    def forward(
        self, noisy: torch.Tensor, timestep: torch.Tensor, conditions: Conditions, keep_attention: bool = False
    ) -> torch.Tensor:
        cond = torch.cat([self.step_embedding(timestep), conditions.global_cond], dim=-1)
        x = noisy.transpose(1, 2)  # (B, D, L)
        skips = []
        for first, second, downsample in self.down:
            x = second(first(x, cond), cond)
            skips.append(x)
            x = downsample(x)
        for block in self.middle:
            x = block(x, cond)
        for (upsample, first, second), skip in zip(self.up, reversed(skips), strict=True):
            x = second(first(torch.cat([upsample(x), skip], dim=1), cond), cond)
        return self.head(x).transpose(1, 2)

"""See-Hear-Feel-style baseline (Li et al. 2022): per-modality encoders, self-attention fusion, a regressor.

The original fuses vision, audio and touch with self-attention over one embedding per modality and
*classifies* discrete actions. The SafeDiff paper used it as a regression model for L future states,
and so do we: image, robot state and the force history (one token per reading, the analogue of the
original's stacked frames; there is no audio) become tokens, a transformer encoder attends across
them, and an MLP on a learned read-out token regresses the normalised plan, trained with MSE.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from safediff_core.errors import ConfigError
from safediff_core.models.blocks import ForceTokenizer, ImageEncoder, transformer_encoder
from safediff_core.models.common import PlanIOConfig


@dataclass(frozen=True)
class SHFConfig(PlanIOConfig):
    """Width and depth of the fusion transformer."""

    model_dim: int = 128
    heads: int = 4
    layers: int = 2
    dropout: float = 0.1

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.model_dim % self.heads:
            raise ConfigError(f"SHFConfig.model_dim ({self.model_dim}) must be a multiple of heads ({self.heads})")


class SeeHearFeelRegressor(nn.Module):
    """(image, state, force history) -> normalised plan (B, L, D), deterministic."""

    stochastic = False

    def __init__(self, config: SHFConfig) -> None:
        super().__init__()
        self.model_config = config
        d = config.model_dim
        self.image_encoder = ImageEncoder(config.image_size, config.image_embed_dim, config.image_channels)
        self.image_token = nn.Linear(config.image_embed_dim, d)
        self.state_token = nn.Linear(config.robot_state_dim, d)
        self.force_tokens = ForceTokenizer(d)
        self.readout = nn.Parameter(torch.zeros(1, 1, d))
        self.modality = nn.Parameter(torch.randn(4, d) * 0.02)  # read-out, image, state, force
        self.fusion = transformer_encoder(d, config.heads, config.layers, config.dropout)
        self.head = nn.Sequential(
            nn.LayerNorm(d), nn.Linear(d, 2 * d), nn.GELU(), nn.Linear(2 * d, config.horizon * config.state_dim)
        )

    def forward(self, image: torch.Tensor, state: torch.Tensor, force_history: torch.Tensor) -> torch.Tensor:
        b = image.shape[0]
        tokens = torch.cat(
            [
                self.readout.expand(b, -1, -1) + self.modality[0],
                self.image_token(self.image_encoder(image))[:, None] + self.modality[1],
                self.state_token(state)[:, None] + self.modality[2],
                self.force_tokens(force_history) + self.modality[3],
            ],
            dim=1,
        )  # (B, 3 + K, d)
        fused = self.fusion(tokens)[:, 0]
        return self.head(fused).view(b, self.model_config.horizon, self.model_config.state_dim)

    def compute_loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return F.mse_loss(self(batch["image"], batch["state"], batch["force_history"]), batch["label"])

    @torch.no_grad()
    def sample(self, image: torch.Tensor, state: torch.Tensor, force_history: torch.Tensor) -> torch.Tensor:
        """The regressed plan (named like the diffusion models' sampler so every policy calls one method)."""
        return self(image, state, force_history)

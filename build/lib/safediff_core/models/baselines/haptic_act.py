"""Haptic-ACT baseline: Action Chunking with Transformers (Zhao et al. 2023) with force input, no audio.

ACT is a conditional VAE. In training, a transformer encoder reads the target chunk with the robot
state and compresses it to a style latent ``z``; the policy (transformer encoder over
``[z, state, force tokens, image feature-map tokens]``, transformer decoder with L learned queries)
reconstructs the chunk. Loss: L1 + ``kl_weight`` x KL (ACT's weight 10). At inference ``z`` is the
prior mean (zero), so the policy is deterministic, and overlapping chunks are fused by temporal
ensembling in the planner (:class:`safediff_core.policies.learned.LearnedPlanner`).

Adaptations: our chunk is L = 16 future tool states (not joint targets), the image is one 64 x 64
camera with our shared CNN (not ResNet-18), and the model is smaller (2 + 2 layers, width 128) to
train on a CPU. All decoder layers are used, with a final LayerNorm; the original code returned only
the first decoder layer's output, a known bug.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from safediff_core.errors import ConfigError
from safediff_core.models.blocks import (
    ForceTokenizer,
    ImageEncoder,
    LearnedPositions,
    transformer_decoder,
    transformer_encoder,
)
from safediff_core.models.common import PlanIOConfig


@dataclass(frozen=True)
class HapticACTConfig(PlanIOConfig):
    """CVAE latent, transformer sizes and the inference-time ensembling rate."""

    model_dim: int = 128
    heads: int = 4
    encoder_layers: int = 2
    decoder_layers: int = 2
    cvae_layers: int = 2
    latent_dim: int = 32
    kl_weight: float = 10.0
    dropout: float = 0.1
    ensemble_decay: float = 0.01
    """Temporal ensembling: the plan made ``i`` calls ago (oldest first) weighs ``exp(-ensemble_decay * i)``
    (ACT's ``k``; 0 averages uniformly)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.model_dim % self.heads:
            raise ConfigError(
                f"HapticACTConfig.model_dim ({self.model_dim}) must be a multiple of heads ({self.heads})"
            )
        if self.kl_weight < 0 or self.ensemble_decay < 0:
            raise ConfigError("HapticACTConfig.kl_weight and ensemble_decay must be >= 0")


class HapticACT(nn.Module):
    """(image, state, force history[, target chunk]) -> normalised chunk (B, L, D)."""

    stochastic = False

    def __init__(self, config: HapticACTConfig) -> None:
        super().__init__()
        self.model_config = config
        d = config.model_dim
        # CVAE encoder (training only): [CLS, state, chunk] -> (mu, logvar)
        self.cvae_cls = nn.Parameter(torch.zeros(1, 1, d))
        self.cvae_state = nn.Linear(config.robot_state_dim, d)
        self.cvae_action = nn.Linear(config.state_dim, d)
        self.cvae_positions = LearnedPositions(2 + config.horizon, d)
        self.cvae = transformer_encoder(d, config.heads, config.cvae_layers, config.dropout)
        self.latent_head = nn.Linear(d, 2 * config.latent_dim)
        # policy
        self.image_encoder = ImageEncoder(config.image_size, config.image_embed_dim, config.image_channels)
        cells = (config.image_size // 2 ** len(config.image_channels)) ** 2
        self.image_token = nn.Linear(config.image_channels[-1], d)
        self.latent_token = nn.Linear(config.latent_dim, d)
        self.state_token = nn.Linear(config.robot_state_dim, d)
        self.force_tokens = ForceTokenizer(d)
        self.positions = LearnedPositions(2 + config.force_history + cells, d)
        self.encoder = transformer_encoder(d, config.heads, config.encoder_layers, config.dropout)
        self.queries = nn.Parameter(torch.randn(config.horizon, d) * 0.02)
        self.decoder = transformer_decoder(d, config.heads, config.decoder_layers, config.dropout)
        self.action_head = nn.Linear(d, config.state_dim)

    def encode_latent(self, state: torch.Tensor, chunk: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """CVAE posterior q(z | state, chunk): (mu, logvar), each (B, latent_dim)."""
        b = state.shape[0]
        tokens = torch.cat(
            [self.cvae_cls.expand(b, -1, -1), self.cvae_state(state)[:, None], self.cvae_action(chunk)], 1
        )
        mu, logvar = self.latent_head(self.cvae(self.cvae_positions(tokens))[:, 0]).chunk(2, dim=-1)
        return mu, logvar

    def decode(
        self, z: torch.Tensor, image: torch.Tensor, state: torch.Tensor, force_history: torch.Tensor
    ) -> torch.Tensor:
        b = image.shape[0]
        tokens = torch.cat(
            [
                self.latent_token(z)[:, None],
                self.state_token(state)[:, None],
                self.force_tokens(force_history),
                self.image_token(self.image_encoder.tokens(image)),
            ],
            dim=1,
        )  # (B, 2 + K + cells, d)
        memory = self.encoder(self.positions(tokens))
        decoded = self.decoder(self.queries.expand(b, -1, -1), memory)  # (B, L, d)
        return self.action_head(decoded)

    def compute_loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        mu, logvar = self.encode_latent(batch["state"], batch["label"])
        z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        prediction = self.decode(z, batch["image"], batch["state"], batch["force_history"])
        kl = -0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(dim=-1).mean()
        return F.l1_loss(prediction, batch["label"]) + self.model_config.kl_weight * kl

    @torch.no_grad()
    def sample(self, image: torch.Tensor, state: torch.Tensor, force_history: torch.Tensor) -> torch.Tensor:
        """The chunk at the prior mean ``z = 0``."""
        z = torch.zeros(image.shape[0], self.model_config.latent_dim, device=image.device)
        return self.decode(z, image, state, force_history)

"""SafeDiff (Sec. 3 of the paper): a conditional diffusion U-Net over the next L end-effector states.

Encoder: Vision-guided Mapping Modules at decreasing temporal scale,
    ``[alpha, beta] = MLP(I, S_hat)``, ``S* = Res(alpha * S* + beta)``, ``S* = Res(Sttn(S*))``, downsample.
Decoder: Tactile-guided Calibration Modules at increasing scale, with U-Net skips,
    ``S* = Res(Sttn(Res(S*)))``, then ``S* = S* + Cttn(S*, MLP(F))`` (Eq. 5), upsample.
``tactile=False`` removes Eq. 5 (and the force encoder) entirely: that is the SafeDiff (V) ablation.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from safediff_core.errors import ConfigError
from safediff_core.models.blocks import (
    Conv1dBlock,
    CrossAttention1d,
    FiLM,
    ForceTokenizer,
    ImageEncoder,
    ResidualBlock1d,
    SelfAttention1d,
    SinusoidalEmbedding,
)
from safediff_core.models.common import Conditions, PlanIOConfig


@dataclass(frozen=True)
class SafeDiffConfig(PlanIOConfig):
    """Architecture of SafeDiff; defaults follow the paper (dims 32-64-128-256, L a multiple of 16)."""

    dims: tuple[int, ...] = (32, 64, 128, 256)
    """Channels of the encoder levels; each level halves the horizon."""
    step_embed_dim: int = 64
    force_token_dim: int = 64
    tactile: bool = True
    """False: the V-only ablation (no cross-attention to force)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        levels = 2 ** len(self.dims)
        if self.horizon % levels:
            raise ConfigError(f"SafeDiffConfig.horizon must be a multiple of {levels} (2**levels), got {self.horizon}")
        if any(d % 8 for d in self.dims):
            raise ConfigError(f"SafeDiffConfig.dims must be multiples of 8, got {self.dims}")

    @property
    def cond_dim(self) -> int:
        """Width of the FiLM condition: image features and the robot state's parts it reads."""
        return self.image_embed_dim + len(self.robot_state_columns)

    def build_net(self) -> SafeDiffNet:
        return SafeDiffNet(self)


class VisionMappingModule(nn.Module):
    """VMM: FiLM from (image, state), ``Res``, ``Res(Sttn(.))``; returns (downsampled, skip)."""

    def __init__(self, c_in: int, c_out: int, cond_dim: int, step_dim: int) -> None:
        super().__init__()
        self.film = FiLM(cond_dim, c_in)
        self.res_in = ResidualBlock1d(c_in, c_out, step_dim)
        self.attention = SelfAttention1d(c_out)
        self.res_out = ResidualBlock1d(c_out, c_out, step_dim)
        self.down = nn.Conv1d(c_out, c_out, 3, stride=2, padding=1)

    def forward(self, x: torch.Tensor, cond: torch.Tensor, step: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.res_in(self.film(x, cond), step)  # (B, C_out, L_i)
        x = self.res_out(self.attention(x), step)
        return self.down(x), x  # (B, C_out, L_i / 2), skip (B, C_out, L_i)


class TactileCalibrationModule(nn.Module):
    """TCM: upsample, concatenate the skip, ``Res(Sttn(Res(.)))``, then Eq. 5 when tactile."""

    def __init__(self, c_in: int, c_out: int, step_dim: int, token_dim: int, tactile: bool) -> None:
        super().__init__()
        self.up = nn.ConvTranspose1d(c_in, c_out, 4, stride=2, padding=1)
        self.res_in = ResidualBlock1d(2 * c_out, c_out, step_dim)
        self.attention = SelfAttention1d(c_out)
        self.res_out = ResidualBlock1d(c_out, c_out, step_dim)
        self.cross = CrossAttention1d(c_out, token_dim) if tactile else None

    def forward(
        self,
        x: torch.Tensor,
        skip: torch.Tensor,
        step: torch.Tensor,
        tokens: torch.Tensor | None,
        keep_attention: bool = False,
    ) -> torch.Tensor:
        x = torch.cat([self.up(x), skip], dim=1)  # (B, 2 C_out, L_i)
        x = self.res_out(self.attention(self.res_in(x, step)), step)
        if self.cross is not None:
            x = x + self.cross(x, tokens, keep_weights=keep_attention)  # Eq. 5
        return x


class SafeDiffNet(nn.Module):
    """The denoiser: (noisy states, step, conditions) -> the clean plan or the noise, as the diffusion
    config's ``prediction_type`` says (every diffusion method predicts the clean plan by default), (B, L, D)."""

    def __init__(self, config: SafeDiffConfig) -> None:
        super().__init__()
        self.config = config
        e = config.step_embed_dim
        self.step_embedding = nn.Sequential(SinusoidalEmbedding(e), nn.Linear(e, 4 * e), nn.Mish(), nn.Linear(4 * e, e))
        self.image_encoder = ImageEncoder(config.image_size, config.image_embed_dim, config.image_channels)
        self.force_tokenizer = ForceTokenizer(config.force_token_dim) if config.tactile else None
        self.register_buffer("state_columns", torch.tensor(config.robot_state_columns), persistent=False)
        channels = (config.state_dim, *config.dims)
        self.encoder = nn.ModuleList(
            VisionMappingModule(c_in, c_out, config.cond_dim, e)
            for c_in, c_out in zip(channels[:-1], channels[1:], strict=True)
        )
        bottom = config.dims[-1]
        self.middle = ResidualBlock1d(bottom, bottom, e)
        ups = (bottom, *reversed(config.dims))  # input channels of each decoder level, then its output
        self.decoder = nn.ModuleList(
            TactileCalibrationModule(c_in, c_out, e, config.force_token_dim, config.tactile)
            for c_in, c_out in zip(ups[:-1], ups[1:], strict=True)
        )
        self.head = nn.Sequential(
            Conv1dBlock(config.dims[0], config.dims[0]), nn.Conv1d(config.dims[0], config.state_dim, 1)
        )

    def encode_conditions(
        self, image: torch.Tensor, robot_state: torch.Tensor, force_history: torch.Tensor
    ) -> Conditions:
        """image (B, 3, H, W) in [0, 1], robot_state (B, 27), force_history (B, K, 3), all normalised."""
        state = robot_state.index_select(-1, self.state_columns)
        global_cond = torch.cat([self.image_encoder(image), state], dim=-1)  # (B, cond_dim)
        tokens = self.force_tokenizer(force_history) if self.force_tokenizer is not None else None
        return Conditions(global_cond, tokens)

    def forward(
        self, noisy: torch.Tensor, timestep: torch.Tensor, conditions: Conditions, keep_attention: bool = False
    ) -> torch.Tensor:
        """noisy (B, L, D), timestep (B,) -> the network's output (B, L, D): the clean plan with the default
        ``prediction_type="sample"``, the noise with ``"epsilon"`` (``models.diffusion.DiffusionConfig``)."""
        step = self.step_embedding(timestep)  # (B, E)
        x = noisy.transpose(1, 2)  # (B, D, L)
        skips = []
        for vmm in self.encoder:
            x, skip = vmm(x, conditions.global_cond, step)
            skips.append(skip)
        x = self.middle(x, step)  # (B, C_bottom, L / 2**levels)
        for tcm, skip in zip(self.decoder, reversed(skips), strict=True):
            x = tcm(x, skip, step, conditions.force_tokens, keep_attention)
        return self.head(x).transpose(1, 2)  # (B, L, D)

    def cross_attention_weights(self) -> list[torch.Tensor]:
        """Attention of each decoder level over the force tokens from the last ``keep_attention`` call."""
        return [
            tcm.cross.last_weights
            for tcm in self.decoder
            if tcm.cross is not None and tcm.cross.last_weights is not None
        ]

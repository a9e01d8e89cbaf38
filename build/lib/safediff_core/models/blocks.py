"""Building blocks shared by every learned method (SafeDiff and the baselines)."""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from safediff_core.errors import ConfigError


def group_count(channels: int, preferred: int = 8) -> int:
    """Largest group count <= ``preferred`` that divides ``channels`` (GroupNorm needs a divisor)."""
    for groups in range(min(preferred, channels), 0, -1):
        if channels % groups == 0:
            return groups
    return 1


class SinusoidalEmbedding(nn.Module):
    """Transformer-style sinusoidal embedding of a scalar (diffusion step, token time)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        if dim % 2:
            raise ConfigError(f"SinusoidalEmbedding dim must be even, got {dim}")
        self.dim = dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B,) -> (B, dim)
        half = self.dim // 2
        freqs = torch.exp(-math.log(10000.0) * torch.arange(half, device=x.device, dtype=torch.float32) / (half - 1))
        args = x.float()[:, None] * freqs[None, :]
        return torch.cat([args.sin(), args.cos()], dim=-1)


class TemporalConv1d(nn.Conv1d):
    """``nn.Conv1d`` with 'same' padding, computed as unfold + one matrix product.

    Planning horizons are tiny (L <= 16): PyTorch's CPU convolution falls back to a slow path at
    these sizes and was 2-3x slower than this formulation in our measurements. Same parameters and
    state-dict keys as ``nn.Conv1d``, so checkpoints do not care which one computed them.
    """

    def __init__(self, c_in: int, c_out: int, kernel: int) -> None:
        if kernel % 2 == 0:
            raise ConfigError(f"TemporalConv1d needs an odd kernel for 'same' padding, got {kernel}")
        super().__init__(c_in, c_out, kernel, padding=kernel // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, C_in, L) -> (B, C_out, L)
        k = self.kernel_size[0]
        b, c, length = x.shape
        windows = F.pad(x, (k // 2, k // 2)).unfold(2, k, 1)  # (B, C_in, L, k)
        windows = windows.permute(0, 2, 1, 3).reshape(b, length, c * k)  # (B, L, C_in * k)
        out = torch.addmm(self.bias, windows.reshape(b * length, c * k), self.weight.reshape(self.out_channels, -1).T)
        return out.reshape(b, length, self.out_channels).transpose(1, 2)


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish over time: (B, C_in, L) -> (B, C_out, L)."""

    def __init__(self, c_in: int, c_out: int, kernel: int = 5) -> None:
        super().__init__()
        self.block = nn.Sequential(
            TemporalConv1d(c_in, c_out, kernel), nn.GroupNorm(group_count(c_out), c_out), nn.Mish()
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.block(x)


class ResidualBlock1d(nn.Module):
    """Two conv blocks with the diffusion-step embedding added in between, plus a skip: ``Res(.)``."""

    def __init__(self, c_in: int, c_out: int, step_dim: int) -> None:
        super().__init__()
        self.first = Conv1dBlock(c_in, c_out)
        self.second = Conv1dBlock(c_out, c_out)
        self.step = nn.Sequential(nn.Mish(), nn.Linear(step_dim, c_out))
        self.skip = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor, step_emb: torch.Tensor) -> torch.Tensor:  # (B, C, L), (B, E)
        h = self.first(x) + self.step(step_emb)[:, :, None]
        return self.second(h) + self.skip(x)


class FiLM(nn.Module):
    """Feature-wise modulation from a condition: ``[alpha, beta] = MLP(cond)``, ``alpha * x + beta``.

    ``alpha`` is parameterised as ``1 + delta`` so a fresh layer starts as the identity.
    """

    def __init__(self, cond_dim: int, channels: int) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * channels))

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:  # (B, C, L), (B, cond_dim)
        delta, beta = self.mlp(cond).chunk(2, dim=-1)
        return (1.0 + delta)[:, :, None] * x + beta[:, :, None]


class SelfAttention1d(nn.Module):
    """Multi-head self-attention over time with a residual: ``x + Attn(Norm(x))`` on (B, C, L).

    Written on ``F.scaled_dot_product_attention`` with one fused qkv projection: at L <= 16 the
    generic ``nn.MultiheadAttention`` spends most of its time on bookkeeping.
    """

    def __init__(self, channels: int, heads: int = 4) -> None:
        super().__init__()
        self.heads = max(1, min(heads, channels // 8))
        self.norm = nn.GroupNorm(group_count(channels), channels)
        self.qkv = nn.Linear(channels, 3 * channels)
        self.out = nn.Linear(channels, channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, length = x.shape
        h = self.norm(x).transpose(1, 2)  # (B, L, C)
        q, k, v = self.qkv(h).view(b, length, 3, self.heads, c // self.heads).permute(2, 0, 3, 1, 4)  # (B, h, L, c/h)
        attended = F.scaled_dot_product_attention(q, k, v).transpose(1, 2).reshape(b, length, c)
        return x + self.out(attended).transpose(1, 2)


class CrossAttention1d(nn.Module):
    """Cross-attention from trajectory features (queries) to condition tokens (keys, values).

    Returns only the attended update, (B, C, L); the caller adds it as a residual (SafeDiff Eq. 5).
    The output projection starts at zero, so a fresh decoder behaves as if it ignored the tokens
    and learns how much to trust touch.
    """

    def __init__(self, channels: int, token_dim: int, heads: int = 4) -> None:
        super().__init__()
        self.heads = max(1, min(heads, channels // 8))
        self.norm = nn.GroupNorm(group_count(channels), channels)
        self.query = nn.Linear(channels, channels)
        self.key_value = nn.Linear(token_dim, 2 * channels)
        self.out = nn.Linear(channels, channels)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)
        self.last_weights: torch.Tensor | None = None

    def forward(self, x: torch.Tensor, tokens: torch.Tensor, keep_weights: bool = False) -> torch.Tensor:
        b, c, length = x.shape
        dh = c // self.heads
        q = self.query(self.norm(x).transpose(1, 2)).view(b, length, self.heads, dh).transpose(1, 2)  # (B, h, L, dh)
        k, v = (
            self.key_value(tokens).view(b, tokens.shape[1], 2, self.heads, dh).permute(2, 0, 3, 1, 4)
        )  # (B, h, K, dh)
        if keep_weights:
            weights = torch.softmax(q @ k.transpose(-1, -2) / dh**0.5, dim=-1)  # (B, h, L, K)
            attended = weights @ v
            self.last_weights = weights.mean(dim=1).detach()  # (B, L, K), averaged over heads
        else:
            attended = F.scaled_dot_product_attention(q, k, v)
            self.last_weights = None
        return self.out(attended.transpose(1, 2).reshape(b, length, c)).transpose(1, 2)


class ImageEncoder(nn.Module):
    """Small CNN (GroupNorm, not BatchNorm, so EMA weights stay consistent): (B, 3, H, W) -> (B, E).

    Random-shift augmentation (pad by ``shift`` and crop back, as in DrQ and Diffusion Policy) is
    applied in training mode only.
    """

    def __init__(
        self, image_size: int = 64, out_dim: int = 128, channels: tuple[int, ...] = (32, 64, 128, 128), shift: int = 4
    ) -> None:
        super().__init__()
        reduction = 2 ** len(channels)
        if image_size % reduction:
            raise ConfigError(f"ImageEncoder with {len(channels)} levels needs an image size divisible by {reduction}")
        self.shift = shift
        layers: list[nn.Module] = []
        c_in = 3
        for c in channels:
            layers += [nn.Conv2d(c_in, c, 3, stride=2, padding=1), nn.GroupNorm(group_count(c), c), nn.Mish()]
            c_in = c
        self.conv = nn.Sequential(*layers)
        flat = channels[-1] * (image_size // reduction) ** 2
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(flat, out_dim), nn.Mish())

    def _random_shift(self, image: torch.Tensor) -> torch.Tensor:
        b, _, h, w = image.shape
        padded = F.pad(image, (self.shift,) * 4, mode="replicate")
        dx = torch.randint(0, 2 * self.shift + 1, (b,), device=image.device)
        dy = torch.randint(0, 2 * self.shift + 1, (b,), device=image.device)
        rows = torch.arange(h, device=image.device)[None, :] + dy[:, None]  # (B, H)
        cols = torch.arange(w, device=image.device)[None, :] + dx[:, None]  # (B, W)
        batch = torch.arange(b, device=image.device)[:, None, None]
        return padded.permute(0, 2, 3, 1)[batch, rows[:, :, None], cols[:, None, :]].permute(0, 3, 1, 2)

    def feature_map(self, image: torch.Tensor) -> torch.Tensor:
        """Convolutional features before the head, (B, C_last, H / 2**n, W / 2**n) (augmented in training)."""
        if self.training and self.shift > 0:
            image = self._random_shift(image)
        return self.conv(image * 2.0 - 1.0)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.head(self.feature_map(image))

    def tokens(self, image: torch.Tensor) -> torch.Tensor:
        """One token per feature-map cell, (B, H' W', C_last): what transformer policies attend over
        (ACT reads a ResNet feature map the same way)."""
        return self.feature_map(image).flatten(2).transpose(1, 2)


class ForceTokenizer(nn.Module):
    """One token per force reading, with a sinusoidal encoding of its age: (B, K, 3) -> (B, K, E)."""

    def __init__(self, token_dim: int = 64) -> None:
        super().__init__()
        self.value = nn.Linear(3, token_dim)
        self.age = SinusoidalEmbedding(token_dim)
        self.mlp = nn.Sequential(nn.Mish(), nn.Linear(token_dim, token_dim), nn.Mish(), nn.Linear(token_dim, token_dim))

    def forward(self, forces: torch.Tensor) -> torch.Tensor:
        k = forces.shape[1]
        ages = self.age(torch.arange(k - 1, -1, -1, device=forces.device))  # newest reading has age 0
        return self.mlp(self.value(forces) + ages[None])


class LearnedPositions(nn.Module):
    """A learned embedding per token slot, added to a (B, N, E) sequence (ACT's and ViT's choice)."""

    def __init__(self, slots: int, dim: int) -> None:
        super().__init__()
        self.table = nn.Parameter(torch.randn(slots, dim) * 0.02)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        return tokens + self.table[: tokens.shape[1]][None]


def transformer_encoder(dim: int, heads: int, layers: int, dropout: float = 0.0) -> nn.TransformerEncoder:
    """Pre-norm transformer encoder over (B, N, dim) tokens, shared by the transformer baselines."""
    layer = nn.TransformerEncoderLayer(
        dim, heads, 4 * dim, dropout=dropout, activation="gelu", batch_first=True, norm_first=True
    )
    return nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)


def transformer_decoder(dim: int, heads: int, layers: int, dropout: float = 0.0) -> nn.TransformerDecoder:
    """Pre-norm transformer decoder: every one of its ``layers`` is applied and the last one's output
    is returned (the original ACT code kept only the first layer's output: a known bug we avoid)."""
    layer = nn.TransformerDecoderLayer(
        dim, heads, 4 * dim, dropout=dropout, activation="gelu", batch_first=True, norm_first=True
    )
    return nn.TransformerDecoder(layer, layers, norm=nn.LayerNorm(dim))

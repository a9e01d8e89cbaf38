"""How a checkpoint stores its weights: ``float32`` (every training run) or ``int8`` (the shipped
models, a quarter of the bytes, so the whole shipped set fits in a git repository).

``int8`` is weight-only, symmetric, per output row, the scheme of LLM.int8's vector-wise
quantisation without its outlier split: every floating-point weight matrix or convolution kernel
``W`` with at least :data:`INT8_MIN_NUMEL` entries is stored as ``q = round(W / s)`` in
``[-127, 127]`` with one float32 scale per row, ``s_r = max_j |W_rj| / 127``; loading returns
``q * s`` in float32, within ``s_r / 2`` of every original entry. Biases, norms and other small
tensors stay float32: they are a few percent of the bytes and the most sensitive per entry.

Why not fewer bits: the closed loop amplifies weight error, and a first probe of SafeDiff V+T with
6-bit rows and with 4-bit groups of 32 (ten ``test_unseen`` scenarios, not kept as a benchmark) moved
its harmful force far more than int8 does (with 6 bits it also lost an opening).
``benchmarks/weight_encoding.py`` measures int8 against float32 for every shipped model: on 20
``test_unseen`` scenarios each, the two agree on every success and their AHF differ by 0.04 N at most.
"""

from __future__ import annotations

import torch

from safediff_core.errors import ConfigError

WEIGHT_ENCODINGS = ("float32", "int8")
INT8_MIN_NUMEL = 1024
"""Smallest floating-point tensor (with two or more dimensions) stored as int8."""
SCALE_SUFFIX = "@scale"
"""Key suffix of an int8 tensor's row scales in the stored file (not a valid module attribute, so
it can never collide with a parameter's name)."""


def check_encoding(encoding: str) -> str:
    if encoding not in WEIGHT_ENCODINGS:
        raise ConfigError(f"unknown weight encoding {encoding!r}; choose one of {', '.join(WEIGHT_ENCODINGS)}")
    return encoding


def _quantised(tensor: torch.Tensor) -> bool:
    return tensor.is_floating_point() and tensor.ndim >= 2 and tensor.numel() >= INT8_MIN_NUMEL


def _row_view(scale: torch.Tensor, ndim: int) -> torch.Tensor:
    return scale.reshape(-1, *([1] * (ndim - 1)))


def encode_state(state: dict[str, torch.Tensor], encoding: str) -> dict[str, torch.Tensor]:
    """The tensors to write for ``state`` (a module's ``state_dict``) in ``encoding``."""
    check_encoding(encoding)
    stored = {}
    for name, tensor in state.items():
        tensor = tensor.detach().contiguous().cpu()
        if encoding == "float32" or not _quantised(tensor):
            stored[name] = tensor.float() if tensor.is_floating_point() else tensor
            continue
        weight = tensor.float()
        scale = weight.reshape(weight.shape[0], -1).abs().amax(dim=1).clamp_min(torch.finfo(torch.float32).tiny) / 127
        stored[name] = torch.round(weight / _row_view(scale, weight.ndim)).clamp(-127, 127).to(torch.int8)
        stored[name + SCALE_SUFFIX] = scale
    return stored


def decode_state(stored: dict[str, torch.Tensor], encoding: str) -> dict[str, torch.Tensor]:
    """The float32 state dict that :func:`encode_state` wrote as ``stored``."""
    check_encoding(encoding)
    state = {}
    for name, tensor in stored.items():
        if name.endswith(SCALE_SUFFIX):
            continue
        scale = stored.get(name + SCALE_SUFFIX)
        if scale is not None:
            state[name] = tensor.float() * _row_view(scale.float(), tensor.ndim)
        else:
            state[name] = tensor.float() if tensor.is_floating_point() else tensor
    return state

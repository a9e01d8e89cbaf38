"""int8 weight storage (models.weight_encoding): each entry within half a row's step of the
original, small tensors and integers stored exactly, an unknown encoding refused."""

from __future__ import annotations

import pytest
import torch

from safediff_core.errors import ConfigError
from safediff_core.models.weight_encoding import INT8_MIN_NUMEL, SCALE_SUFFIX, decode_state, encode_state


def _state() -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    kernel = torch.randn(64, 32, 3, generator=generator)
    kernel[5] = 0.0  # an all-zero row must not divide by zero
    kernel[7, 0, 0] = 40.0  # one outlier coarsens only its own row
    return {
        "conv.weight": kernel,
        "linear.weight": torch.randn(48, 96, generator=generator),
        "linear.bias": torch.randn(48, generator=generator),
        "small.weight": torch.randn(4, 8, generator=generator),
        "steps": torch.tensor([3, 5]),
    }


def test_int8_keeps_each_weight_within_half_a_step_of_its_row():
    state = _state()
    stored = encode_state(state, "int8")
    assert stored["conv.weight"].dtype == torch.int8 and stored["conv.weight" + SCALE_SUFFIX].shape == (64,)
    assert stored["linear.bias"].dtype == torch.float32 and state["small.weight"].numel() < INT8_MIN_NUMEL
    decoded = decode_state(stored, "int8")
    assert list(decoded) == list(state)
    for name in ("conv.weight", "linear.weight"):
        rows = state[name].reshape(state[name].shape[0], -1)
        step = rows.abs().amax(dim=1) / 127
        error = (decoded[name] - state[name]).reshape(rows.shape).abs()
        assert torch.all(error <= step[:, None] / 2 + 1e-7), name
        assert decoded[name].dtype == torch.float32
    assert torch.equal(decoded["conv.weight"][5], torch.zeros(32, 3))
    others = torch.cat([decoded["conv.weight"][:7], decoded["conv.weight"][8:]]) - torch.cat(
        [state["conv.weight"][:7], state["conv.weight"][8:]]
    )
    assert others.abs().max() < 0.05  # the outlier's row step (40/127) stays in its row
    for name in ("linear.bias", "small.weight", "steps"):
        assert torch.equal(decoded[name], state[name]), name


def test_float32_stores_the_state_as_it_is():
    state = _state()
    decoded = decode_state(encode_state(state, "float32"), "float32")
    assert all(torch.equal(decoded[k], v) for k, v in state.items())


def test_an_unknown_encoding_is_refused_by_name():
    with pytest.raises(ConfigError, match="int4"):
        encode_state(_state(), "int4")

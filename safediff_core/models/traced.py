"""A diffusion planner's denoiser traced and frozen with TorchScript, for planning at batch 1 on a CPU.

One forward pass of the paper-size U-Net at batch 1 is thousands of small operators, and on a CPU
their dispatch, not their arithmetic, is most of its time. Tracing records the pass once as a graph;
freezing inlines the weights and ``torch.jit.optimize_for_inference`` folds and fuses what it can,
which cuts a pass by about a third to a half (``benchmarks/results/ddim_steps.md``).

A traced graph is specialised to the shapes it was traced with, so :class:`TracedDenoiser` keeps one
per input layout and traces on first use. Its output agrees with the eager network's to float
rounding (~1e-6 to 1e-5 in normalised units), not bit for bit: evaluations and training keep the eager
network, whose results must repeat exactly on the same code; the traced one is the deployment path
(``LearnedPlanner(..., traced=True)``) that plan latency is measured on.
"""

from __future__ import annotations

import warnings

import torch
from torch import nn

from safediff_core.models.common import Conditions


class FlatDenoiser(nn.Module):
    """``net(noisy, step, Conditions)`` with the conditions as plain tensors, which graph capture
    (tracing, ``torch.compile``) needs."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, noisy: torch.Tensor, timestep: torch.Tensor, global_cond: torch.Tensor, *tokens: torch.Tensor):
        return self.net(noisy, timestep, Conditions(global_cond, tokens[0] if tokens else None))


class FlatEncoder(nn.Module):
    """``net.encode_conditions`` returning plain tensors (the global condition, then the force tokens
    when the network reads force), which graph capture needs."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, image: torch.Tensor, state: torch.Tensor, force_history: torch.Tensor):
        conditions = self.net.encode_conditions(image, state, force_history)
        tokens = () if conditions.force_tokens is None else (conditions.force_tokens,)
        return (conditions.global_cond, *tokens)


class TracedDenoiser:
    """Calls like the network it wraps (``denoiser(noisy, timestep, conditions)``, and
    :meth:`encode_conditions`), through a frozen TorchScript graph per input layout.

    The encoder is traced too: with one or two passes per plan (flow matching, a distilled student)
    encoding the image and force is a third to a half of a plan, and most of its eager time is
    dispatch."""

    def __init__(self, net: nn.Module) -> None:
        self.net = net.eval()
        self._graphs: dict[tuple, torch.jit.ScriptModule] = {}
        self._encoders: dict[tuple, torch.jit.ScriptModule] = {}

    def encode_conditions(self, image: torch.Tensor, state: torch.Tensor, force_history: torch.Tensor) -> Conditions:
        inputs = (image, state, force_history)
        key = tuple(tuple(x.shape) for x in inputs)
        graph = self._encoders.get(key)
        if graph is None:
            graph = self._encoders[key] = _freeze(FlatEncoder(self.net), inputs)
        out = graph(*inputs)
        return Conditions(out[0], out[1] if len(out) > 1 else None)

    def __call__(
        self, noisy: torch.Tensor, timestep: torch.Tensor, conditions: Conditions, keep_attention: bool = False
    ) -> torch.Tensor:
        if keep_attention:
            raise ValueError("a traced denoiser keeps no attention weights: sample with the eager network")
        inputs = (noisy, timestep, conditions.global_cond)
        if conditions.force_tokens is not None:
            inputs += (conditions.force_tokens,)
        key = tuple(tuple(x.shape) for x in inputs)
        graph = self._graphs.get(key)
        if graph is None:
            graph = self._graphs[key] = _freeze(FlatDenoiser(self.net), inputs)
        return graph(*inputs)


def _freeze(module: nn.Module, inputs: tuple[torch.Tensor, ...]) -> torch.jit.ScriptModule:
    """``module`` traced on ``inputs``, frozen and optimised for inference."""
    with torch.no_grad(), warnings.catch_warnings():
        # the tracer warns about Python values taken from shapes; the graph is per shape anyway
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        traced = torch.jit.trace(module.eval(), inputs, check_trace=False)
        return torch.jit.optimize_for_inference(torch.jit.freeze(traced))

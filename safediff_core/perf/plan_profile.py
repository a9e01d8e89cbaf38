"""Where SafeDiff's plan latency goes (issue #7): the evidence behind the ``plan_ms_p50`` target.

A plan is ``sample_steps`` sequential forward passes of the noise network at batch 1. This module
measures, in one run on the current machine, what bounds one forward pass:

* the operator count and the time the profiler attributes to each operator (``torch.profiler``);
* the compute kernels alone (matrix products and convolutions), i.e. what remains if every other
  operator and all of Python cost nothing;
* reading every weight once (is memory bandwidth the bound?);
* the same network traced and frozen (``torch.jit``), which removes most Python and dispatcher
  overhead: an upper bound on what graph capture buys without changing the architecture.
"""

from __future__ import annotations

from pathlib import Path

import torch

from safediff_core.perf.measurement import median_ms, write_measurement

KERNEL_OPS = ("aten::addmm", "aten::mm", "aten::bmm", "aten::_slow_conv2d_forward", "aten::slow_conv_transpose2d")
"""Operators that do the arithmetic; everything else is layout, normalisation, activation, bookkeeping."""


class _TraceableNet(torch.nn.Module):
    """The noise network with plain-tensor inputs, so ``torch.jit.trace`` can capture it."""

    def __init__(self, net: torch.nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, noisy, timestep, global_cond, force_tokens):
        from safediff_core.models.common import Conditions

        return self.net(noisy, timestep, Conditions(global_cond, force_tokens))


def profile_plan(threads: int = 2, repeats: int = 30) -> dict:
    """Profile one SafeDiff plan at batch 1 (default size, untrained weights: the cost does not depend
    on their values)."""
    from torch.profiler import ProfilerActivity, profile

    from safediff_core.models.registry import build_model
    from safediff_core.perf.bench import model_inputs

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = build_model("safediff").eval()
    image, state, force = model_inputs(1)
    steps = model.diffusion_config.sample_steps
    with torch.no_grad():
        conditions = model.net.encode_conditions(image, state, force)
        noisy = torch.randn(1, model.model_config.horizon, model.model_config.state_dim)
        timestep = torch.tensor([50])
        model.sample(image, state, force)  # warm-up
        out: dict = {
            "threads": threads,
            "sample_steps": steps,
            "plan_ms": median_ms(lambda: model.sample(image, state, force), repeats),
            "encode_ms": median_ms(lambda: model.net.encode_conditions(image, state, force), repeats),
            "forward_ms": median_ms(lambda: model.net(noisy, timestep, conditions), repeats),
        }
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for _ in range(repeats):
                model.net(noisy, timestep, conditions)
        events = prof.key_averages()
        total_us = sum(e.self_cpu_time_total for e in events)
        out["ops_per_forward"] = sum(e.count for e in events) / repeats  # nested events included
        out["kernel_ms_per_forward"] = sum(e.self_cpu_time_total for e in events if e.key in KERNEL_OPS) / repeats / 1e3
        out["profiled_ms_per_forward"] = total_us / repeats / 1e3
        out["top_ops"] = [
            {
                "op": e.key,
                "calls_per_forward": e.count / repeats,
                "ms_per_forward": e.self_cpu_time_total / repeats / 1e3,
            }
            for e in sorted(events, key=lambda e: -e.self_cpu_time_total)[:12]
        ]
        weights = [p.detach() for p in model.net.parameters()]
        out["weights_mb"] = sum(w.numel() * w.element_size() for w in weights) / 1e6
        out["read_all_weights_ms"] = median_ms(lambda: [w.sum() for w in weights], repeats)
        frozen = torch.jit.optimize_for_inference(
            torch.jit.freeze(
                torch.jit.trace(
                    _TraceableNet(model.net).eval(),
                    (noisy, timestep, conditions.global_cond, conditions.force_tokens),
                    check_trace=False,
                )
            )
        )
        args = (noisy, timestep, conditions.global_cond, conditions.force_tokens)
        for _ in range(3):
            frozen(*args)
        out["frozen_forward_ms"] = median_ms(lambda: frozen(*args), repeats)
        out["frozen_max_abs_diff"] = float((frozen(*args) - model.net(noisy, timestep, conditions)).abs().max())
    out["kernel_floor_plan_ms"] = out["kernel_ms_per_forward"] * steps + out["encode_ms"]
    out["frozen_plan_ms_estimate"] = out["frozen_forward_ms"] * steps + out["encode_ms"]
    return out


def profile_markdown(record: dict) -> str:
    """The table of :func:`profile_plan`'s figures (generated; nothing typed by hand)."""
    f = record["figures"]
    lines = [
        f"Plan profile at commit `{record['git_commit'][:12]}` on {record['machine']['cpu_count']} cores "
        f"({record['machine']['processor']}), SafeDiff default size, batch 1, {f['threads']} threads, "
        f"DDIM {f['sample_steps']}.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| plan (eager) | {f['plan_ms']:.1f} ms |",
        f"| one forward pass (eager) | {f['forward_ms']:.2f} ms |",
        f"| profiler events per forward pass (nested operators counted) | {f['ops_per_forward']:.0f} |",
        f"| compute kernels per forward (matmul, conv) | {f['kernel_ms_per_forward']:.2f} ms |",
        f"| weights | {f['weights_mb']:.1f} MB |",
        f"| reading every weight once | {f['read_all_weights_ms']:.2f} ms |",
        f"| one forward pass traced and frozen (`torch.jit`) | {f['frozen_forward_ms']:.2f} ms "
        f"(max abs diff {f['frozen_max_abs_diff']:.1e}) |",
        f"| plan if only the kernels cost (floor) | {f['kernel_floor_plan_ms']:.1f} ms |",
        f"| plan with the frozen network (estimate) | {f['frozen_plan_ms_estimate']:.1f} ms |",
        "",
        "| operator | calls per forward | self ms per forward |",
        "|---|---|---|",
        *(f"| `{o['op']}` | {o['calls_per_forward']:.0f} | {o['ms_per_forward']:.3f} |" for o in f["top_ops"]),
    ]
    return "\n".join(lines) + "\n"


def write_plan_profile(out_path: Path, threads: int = 2, repeats: int = 30) -> dict:
    """Run :func:`profile_plan` and write ``out_path`` (JSON) and the markdown table beside it."""
    return write_measurement(out_path, lambda: profile_plan(threads, repeats), profile_markdown)

"""Where SafeDiff's plan latency goes: the evidence behind the ``plan_ms_p50`` target.

A plan is ``sample_steps`` sequential forward passes of the noise network at batch 1. This module
measures, in one run on the current machine, what bounds one forward pass:

* the operator count and the time the profiler attributes to each operator (``torch.profiler``);
* the compute kernels alone (matrix products and convolutions), i.e. what remains if every other
  operator and all of Python cost nothing;
* reading every weight once (is memory bandwidth the bound?);
* the same network captured as a graph, which removes most Python and dispatcher overhead without
  changing the architecture: traced and frozen with TorchScript (:mod:`safediff_core.models.traced`,
  the deployment path) and, with ``inductor``, compiled by ``torch.compile`` (C++ kernels that fuse
  the normalisation, activation and layout operators; a minute's compile), which was measured to
  buy no more than TorchScript and so is not a deployment path.

The plan is timed at ``quick``'s DDIM steps (:data:`~safediff_core.training.recipes.PROFILE_SAMPLE_STEPS`).
"""

from __future__ import annotations

from pathlib import Path

import torch

from safediff_core.models.traced import FlatDenoiser, TracedDenoiser
from safediff_core.utils.measurement import median_ms, write_measurement
from safediff_core.utils.threads import set_process_threads

KERNEL_OPS = ("aten::addmm", "aten::mm", "aten::bmm", "aten::_slow_conv2d_forward", "aten::slow_conv_transpose2d")
"""Operators that do the arithmetic; everything else is layout, normalisation, activation, bookkeeping."""

GRAPHS = {"torchscript": "TorchScript (traced, frozen)", "inductor": "Inductor (`torch.compile`)"}


def profile_plan(threads: int = 2, repeats: int = 30, inductor: bool = True) -> dict:
    """Profile one SafeDiff plan at batch 1 (default size, untrained weights: the cost does not depend
    on their values); one forward pass traced (and with ``inductor`` compiled) besides eager."""
    from torch.profiler import ProfilerActivity, profile

    from safediff_core.models.registry import build_model
    from safediff_core.perf.bench import model_inputs
    from safediff_core.training.recipes import PROFILE_SAMPLE_STEPS

    set_process_threads(threads)
    torch.manual_seed(0)
    model = build_model("safediff").eval()
    image, state, force = model_inputs(1)
    steps = PROFILE_SAMPLE_STEPS["quick"]
    with torch.no_grad():
        conditions = model.net.encode_conditions(image, state, force)
        noisy = torch.randn(1, model.model_config.horizon, model.model_config.state_dim)
        timestep = torch.tensor([50])
        model.sample(image, state, force, steps=steps)  # warm-up
        out: dict = {
            "threads": threads,
            "sample_steps": steps,
            "plan_ms": median_ms(lambda: model.sample(image, state, force, steps=steps), repeats),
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
        eager = model.net(noisy, timestep, conditions)
        graphs = {"torchscript": TracedDenoiser(model.net)}
        if inductor:
            compiled = torch.compile(FlatDenoiser(model.net).eval(), dynamic=False)
            graphs["inductor"] = lambda x, t, c, keep_attention=False: compiled(x, t, c.global_cond, c.force_tokens)
        for name, graph in graphs.items():
            for _ in range(3):  # capture, then warm
                graph(noisy, timestep, conditions)
            out[f"{name}_forward_ms"] = median_ms(lambda g=graph: g(noisy, timestep, conditions), repeats)
            out[f"{name}_max_abs_diff"] = float((graph(noisy, timestep, conditions) - eager).abs().max())
            out[f"{name}_plan_ms"] = median_ms(
                lambda g=graph: model.sample(image, state, force, steps=steps, denoiser=g), repeats
            )
    out["kernel_floor_plan_ms"] = out["kernel_ms_per_forward"] * steps + out["encode_ms"]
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
        *(
            f"| one forward pass through {GRAPHS[b]} | {f[f'{b}_forward_ms']:.2f} ms "
            f"(max abs diff {f[f'{b}_max_abs_diff']:.1e}) |"
            for b in GRAPHS
            if f"{b}_forward_ms" in f
        ),
        f"| plan if only the kernels cost (floor) | {f['kernel_floor_plan_ms']:.1f} ms |",
        *(f"| plan through {GRAPHS[b]} | {f[f'{b}_plan_ms']:.1f} ms |" for b in GRAPHS if f"{b}_plan_ms" in f),
        "",
        "| operator | calls per forward | self ms per forward |",
        "|---|---|---|",
        *(f"| `{o['op']}` | {o['calls_per_forward']:.0f} | {o['ms_per_forward']:.3f} |" for o in f["top_ops"]),
    ]
    return "\n".join(lines) + "\n"


def write_plan_profile(out_path: Path, threads: int = 2, repeats: int = 30, inductor: bool = True) -> dict:
    """Run :func:`profile_plan` and write ``out_path`` (JSON) and the markdown table beside it."""
    return write_measurement(out_path, lambda: profile_plan(threads, repeats, inductor), profile_markdown)

"""Where SafeDiff's training time goes: the evidence behind the ``make reproduce`` target.

``make reproduce`` at ``quick`` spends most of its time training (fourteen runs over notebooks 02-07),
so its time is bound by the cost of one optimiser step. This module measures one step the way
:func:`safediff_core.training.train_planner` takes it (a batch assembled from the uint8 window store,
the diffusion loss, backward, AdamW, the EMA update), in one run on the current machine:

* each phase's time, and the image encoder's share of forward plus backward;
* the operators that take the time (``torch.profiler``);
* the two speed-ups that keep the method but not the arithmetic, each with a check of whether the
  parameters after a few steps are bit-identical to the reference: PyTorch's fused CPU AdamW, and one
  thread per process (two trainings side by side instead of one on two threads). Training uses the
  fused AdamW (its last bits differ, so results are regenerated and their spread across training
  seeds is reported rather than bit identity across versions); the reference step here stays the
  for-loop AdamW so the comparison is like for like.
"""

from __future__ import annotations

import copy
from pathlib import Path

import torch

from safediff_core.utils.measurement import median_ms, write_measurement
from safediff_core.utils.threads import set_process_threads

IDENTITY_STEPS = 3
"""Optimiser steps after which two variants' parameters are compared bit for bit."""


def _store(batch: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A window store shaped like :meth:`WindowDataset.tensors` (uint8 HWC images), random values."""
    from safediff_core.models.safediff import SafeDiffConfig

    c = SafeDiffConfig()
    g = torch.Generator().manual_seed(seed)
    return {
        "image": torch.randint(0, 256, (batch, c.image_size, c.image_size, 3), dtype=torch.uint8, generator=g),
        "state": torch.randn(batch, c.robot_state_dim, generator=g),
        "force_history": torch.randn(batch, c.force_history, 3, generator=g),
        "label": torch.rand(batch, c.horizon, c.state_dim, generator=g) * 2 - 1,
    }


def _train_steps(model, optimizer, batch: dict, steps: int) -> list[torch.Tensor]:
    """``steps`` optimiser steps with fixed noise draws; the parameters afterwards."""
    for i in range(steps):
        torch.manual_seed(i)
        loss = model.compute_loss(batch)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    return [p.detach().clone() for p in model.parameters()]


def _bit_identical(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a, b, strict=True))


def profile_training(threads: int = 2, batch_size: int | None = None, repeats: int = 5) -> dict:
    """Profile one SafeDiff training step (default size) at the ``quick`` recipe's batch size."""
    from diffusers.training_utils import EMAModel
    from torch.profiler import ProfilerActivity, profile

    from safediff_core.models.registry import build_model
    from safediff_core.training import assemble_batch, train_config_for_profile

    recipe = train_config_for_profile("quick")
    batch_size = batch_size or recipe.batch_size
    set_process_threads(threads)
    torch.manual_seed(0)
    model = build_model("safediff").train()
    initial = copy.deepcopy(model.state_dict())
    optimizer = torch.optim.AdamW(model.parameters(), lr=recipe.lr, weight_decay=recipe.weight_decay)
    ema = EMAModel(model.parameters(), decay=recipe.ema_decay)
    store = _store(batch_size)
    index = torch.arange(batch_size)
    batch = assemble_batch(store, index, torch.device("cpu"))

    def forward_backward():
        optimizer.zero_grad(set_to_none=True)
        model.compute_loss(batch).backward()

    def full_step():
        loss = model.compute_loss(assemble_batch(store, index, torch.device("cpu")))
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        ema.step(model.parameters())

    out: dict = {"threads": threads, "batch_size": batch_size, "parameters": sum(p.numel() for p in model.parameters())}
    out["step_ms"] = median_ms(full_step, repeats, warmup=True)
    out["samples_per_s"] = batch_size / out["step_ms"] * 1e3
    out["batch_ms"] = median_ms(lambda: assemble_batch(store, index, torch.device("cpu")), repeats, warmup=True)
    out["forward_ms"] = median_ms(lambda: model.compute_loss(batch), repeats, warmup=True)  # with autograd's graph
    out["backward_ms"] = median_ms(forward_backward, repeats, warmup=True) - out["forward_ms"]
    out["optimizer_ms"] = median_ms(optimizer.step, repeats, warmup=True)
    out["ema_ms"] = median_ms(lambda: ema.step(model.parameters()), repeats, warmup=True)

    def encoder_forward_backward():
        model.zero_grad(set_to_none=True)
        model.net.image_encoder(batch["image"]).sum().backward()

    out["image_encoder_forward_backward_ms"] = median_ms(encoder_forward_backward, repeats, warmup=True)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(repeats):
            full_step()
    events = prof.key_averages()
    out["top_ops"] = [
        {"op": e.key, "calls_per_step": e.count / repeats, "ms_per_step": e.self_cpu_time_total / repeats / 1e3}
        for e in sorted(events, key=lambda e: -e.self_cpu_time_total)[:12]
    ]

    def fresh(**adamw) -> tuple[torch.nn.Module, torch.optim.Optimizer]:
        variant = build_model("safediff").train()
        variant.load_state_dict(initial)
        return variant, torch.optim.AdamW(variant.parameters(), lr=recipe.lr, weight_decay=recipe.weight_decay, **adamw)

    reference = _train_steps(*fresh(), batch, IDENTITY_STEPS)
    out["reference_repeatable"] = _bit_identical(reference, _train_steps(*fresh(), batch, IDENTITY_STEPS))
    # ^ a "no" below then means the variant's arithmetic differs, not that training is nondeterministic
    fused_model, fused = fresh(fused=True)
    fused_params = _train_steps(fused_model, fused, batch, IDENTITY_STEPS)
    out["fused_adamw_bit_identical"] = _bit_identical(reference, fused_params)
    out["fused_optimizer_ms"] = median_ms(fused.step, repeats, warmup=True)
    if threads > 1:
        set_process_threads(1)
        try:
            one_model, one_optimizer = fresh()
            out["one_thread_bit_identical"] = _bit_identical(
                reference, _train_steps(one_model, one_optimizer, batch, IDENTITY_STEPS)
            )
            model.load_state_dict(initial)
            out["one_thread_samples_per_s"] = batch_size / median_ms(full_step, repeats, warmup=True) * 1e3
        finally:
            set_process_threads(threads)
        out["two_processes_samples_per_s_bound"] = 2 * out["one_thread_samples_per_s"]
    return out


def train_profile_markdown(record: dict) -> str:
    """The table of :func:`profile_training`'s figures (generated; nothing typed by hand)."""
    f = record["figures"]
    fb = f["forward_ms"] + f["backward_ms"]
    lines = [
        f"Training-step profile at commit `{record['git_commit'][:12]}` on {record['machine']['cpu_count']} cores "
        f"({record['machine']['processor']}), SafeDiff default size ({f['parameters'] / 1e6:.2f} M parameters), "
        f"batch {f['batch_size']}, {f['threads']} threads.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| one training step | {f['step_ms']:.1f} ms ({f['samples_per_s']:.0f} samples/s) |",
        f"| batch from the uint8 store | {f['batch_ms']:.2f} ms |",
        f"| forward (diffusion loss) | {f['forward_ms']:.1f} ms |",
        f"| backward | {f['backward_ms']:.1f} ms |",
        f"| of forward + backward: the image encoder | {f['image_encoder_forward_backward_ms']:.1f} ms "
        f"({100 * f['image_encoder_forward_backward_ms'] / fb:.0f}%) |",
        f"| AdamW (for-loop implementation, the default on CPU) | {f['optimizer_ms']:.1f} ms |",
        f"| EMA update | {f['ema_ms']:.1f} ms |",
        f"| the reference's {IDENTITY_STEPS} steps repeated: bit-identical | "
        f"{'yes' if f['reference_repeatable'] else 'no'} |",
        f"| AdamW `fused=True` | {f['fused_optimizer_ms']:.1f} ms, bit-identical after {IDENTITY_STEPS} steps: "
        f"{'yes' if f['fused_adamw_bit_identical'] else 'no'} |",
    ]
    if "one_thread_samples_per_s" in f:
        lines += [
            f"| one thread | {f['one_thread_samples_per_s']:.0f} samples/s, bit-identical after {IDENTITY_STEPS} "
            f"steps: {'yes' if f['one_thread_bit_identical'] else 'no'} |",
            f"| two one-thread trainings side by side (upper bound) | "
            f"{f['two_processes_samples_per_s_bound']:.0f} samples/s |",
        ]
    lines += [
        "",
        "| operator | calls per step | self ms per step |",
        "|---|---|---|",
        *(f"| `{o['op']}` | {o['calls_per_step']:.0f} | {o['ms_per_step']:.2f} |" for o in f["top_ops"]),
    ]
    return "\n".join(lines) + "\n"


def write_train_profile(out_path: Path, threads: int = 2, batch_size: int | None = None, repeats: int = 5) -> dict:
    """Run :func:`profile_training` and write ``out_path`` (JSON) and the markdown table beside it."""
    return write_measurement(out_path, lambda: profile_training(threads, batch_size, repeats), train_profile_markdown)

"""What one training of each learned method costs, part by part: why ``make reproduce`` takes as long as it does.

For every learned method at the profile's network size, on the profile's dataset and on this machine:

* one optimiser step at the recipe's batch size (the loop's fused AdamW), and so the steps of an epoch;
* the EMA model's validation loss over the validation windows;
* one set of closed-loop validation rollouts (the recipe's count, in lockstep as the loop runs them).

The rollouts run an **untrained** model, so every episode lasts its full time limit: an upper bound on
a trained model's rollouts, whose episodes end when the door opens. With the parts known, a recipe
(epochs, rollouts per epoch, which methods) can be costed before anyone trains it.
"""

from __future__ import annotations

from pathlib import Path

import torch

from safediff_core.utils.measurement import median_ms, write_measurement
from safediff_core.utils.threads import set_process_threads

STEPS = 8
"""Optimiser steps timed per method (after one untimed step)."""


def training_budget(dataset_dir: Path, profile: str = "quick", methods: tuple[str, ...] | None = None) -> dict:
    """Per method: ``step_ms``, ``epoch_steps``, ``epoch_train_s``, ``val_loss_s``, ``rollout_s`` and
    ``epoch_s`` (their sum, what an epoch with rollouts costs), plus the window-loading time they share."""
    import time

    from safediff_core.data.index import load_index
    from safediff_core.data.windows import WindowDataset, split_episodes
    from safediff_core.models.registry import build_model
    from safediff_core.task.methods import learned_methods
    from safediff_core.training import (
        assemble_batch,
        diffusion_config_for_profile,
        model_config_for_profile,
        train_config_for_profile,
    )
    from safediff_core.training.loop import RolloutScorer, validation_loss

    recipe = train_config_for_profile(profile)
    set_process_threads(recipe.threads)
    device = torch.device("cpu")
    start = time.perf_counter()
    train_ids, val_ids = split_episodes(load_index(dataset_dir, "train"), recipe.val_fraction, recipe.seed)
    train_set = WindowDataset(dataset_dir, "train", train_ids)
    train = train_set.tensors()
    val = WindowDataset(dataset_dir, "train", val_ids, normalizer=train_set.normalizer).tensors() if val_ids else None
    load_s = time.perf_counter() - start
    scorer = RolloutScorer(recipe.rollout_episodes, recipe.seed) if recipe.rollout_episodes else None
    epoch_steps = len(train["state"]) // recipe.batch_size
    rows = {}
    try:
        for method in methods or learned_methods():
            torch.manual_seed(0)
            network = model_config_for_profile(profile, method), diffusion_config_for_profile(profile, method)
            model = build_model(method, *network).to(device)
            optimizer = torch.optim.AdamW(model.parameters(), lr=recipe.lr, fused=True)
            generator = torch.Generator().manual_seed(0)

            def step(model=model, optimizer=optimizer, generator=generator) -> None:
                index = torch.randint(0, len(train["state"]), (recipe.batch_size,), generator=generator)
                loss = model.compute_loss(assemble_batch(train, index, device))
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()

            step_ms = median_ms(step, STEPS, warmup=True)
            model.eval()
            t0 = time.perf_counter()
            if val is not None:  # a dataset too small to hold validation episodes has none, as in the loop
                validation_loss(model, val, 256, device)
            val_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            if scorer is not None:
                scorer.score(model, train_set.normalizer)
            rollout_s = time.perf_counter() - t0 if scorer is not None else 0.0
            train_s = epoch_steps * step_ms / 1e3
            rows[method] = {
                "step_ms": step_ms,
                "epoch_steps": epoch_steps,
                "epoch_train_s": train_s,
                "val_loss_s": val_s,
                "rollout_s": rollout_s,
                "epoch_s": train_s + val_s + rollout_s,
            }
    finally:
        if scorer is not None:
            scorer.close()
    return {
        "profile": profile,
        "batch_size": recipe.batch_size,
        "epochs": recipe.epochs,
        "rollout_episodes": recipe.rollout_episodes,
        "train_windows": len(train["state"]),
        "load_windows_s": load_s,
        "methods": rows,
    }


def budget_markdown(record: dict) -> str:
    f = record["figures"]
    lines = [
        f"Training budget at `{f['profile']}` (`benchmarks/training_budget.py`), commit `{record['git_commit'][:12]}`, "
        f"{record['machine']}: {f['train_windows']} training windows, batch {f['batch_size']}, "
        f"{f['rollout_episodes']} validation rollouts per epoch (untrained models: full-length episodes, an upper "
        f"bound), loading the windows {f['load_windows_s']:.0f} s per training.",
        "",
        "| method | one step (ms) | steps per epoch | training (s per epoch) | validation loss (s) | rollouts (s) "
        f"| one epoch (s) | {f['epochs']} epochs + loading (min) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    total = 0.0
    for method, r in f["methods"].items():
        run_s = f["epochs"] * r["epoch_s"] + f["load_windows_s"]
        total += run_s
        lines.append(
            f"| {method} | {r['step_ms']:.0f} | {r['epoch_steps']} | {r['epoch_train_s']:.0f} | {r['val_loss_s']:.1f} "
            f"| {r['rollout_s']:.0f} | {r['epoch_s']:.0f} | {run_s / 60:.1f} |"
        )
    lines += ["", f"One training of every method listed: {total / 60:.0f} minutes.", ""]
    return "\n".join(lines)


def write_training_budget(out_path: Path, dataset_dir: Path, profile: str = "quick") -> dict:
    return write_measurement(out_path, lambda: training_budget(dataset_dir, profile), budget_markdown)

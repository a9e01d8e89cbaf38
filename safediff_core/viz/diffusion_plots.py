"""Figures of the diffusion planners: shapes, noising, denoising, training curves, attention."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from matplotlib.ticker import MaxNLocator


def layer_shapes(net: torch.nn.Module, call) -> pd.DataFrame:
    """Output shape of every VMM / TCM / middle / head module during ``call()`` (one forward pass).

    Uses forward hooks, so it shows what really flows through the network, not what a diagram says.
    """
    rows, handles = [], []
    watched = {name: m for name, m in net.named_modules() if name.count(".") <= 1 and name}

    def hook(name):
        def record(_module, _inputs, output):
            first = output[0] if isinstance(output, tuple) else output
            if isinstance(first, torch.Tensor):
                shapes = [tuple(o.shape) for o in output] if isinstance(output, tuple) else [tuple(output.shape)]
                rows.append({"module": name, "type": type(_module).__name__, "output": " + ".join(map(str, shapes))})

        return record

    for name, module in watched.items():
        handles.append(module.register_forward_hook(hook(name)))
    try:
        call()
    finally:
        for handle in handles:
            handle.remove()
    return pd.DataFrame(rows).drop_duplicates("module")


def plot_forward_noising(label: np.ndarray, scheduler, steps: list[int], seed: int = 0) -> plt.Figure:
    """A normalised plan (L, D) noised to several diffusion steps: x-y of the positions, and every channel."""
    x0 = torch.as_tensor(label, dtype=torch.float32)[None]
    noise = torch.randn(x0.shape, generator=torch.Generator().manual_seed(seed))
    fig, axes = plt.subplots(1, len(steps), figsize=(2.6 * len(steps), 2.8), sharex=True, sharey=True)
    for ax, t in zip(axes, steps, strict=True):
        noisy = scheduler.add_noise(x0, noise, torch.tensor([t]))[0].numpy()
        ax.plot(label[:, 0], label[:, 1], color="0.6", lw=2, label="clean plan")
        points = ax.scatter(noisy[:, 0], noisy[:, 1], c=np.arange(1, len(noisy) + 1), cmap="viridis", s=14, zorder=3)
        alpha_bar = float(scheduler.alphas_cumprod[t])
        ax.set_title(f"t = {t}\n" + r"$\sqrt{\bar\alpha_t}$" + f" = {alpha_bar**0.5:.2f}", fontsize=9)
        ax.set_xlim(-3, 3)
        ax.set_ylim(-3, 3)
    axes[0].set_ylabel("y (normalised)")
    axes[0].legend(fontsize=7, loc="lower left")
    for ax in axes:
        ax.set_xlabel("x (normalised)")
    fig.tight_layout()
    bar = fig.colorbar(points, ax=list(axes), fraction=0.02, pad=0.01, label="planned state (1 = next)")
    bar.locator = MaxNLocator(integer=True)  # a state's index: no fractional ticks
    bar.update_ticks()
    return fig


def plot_denoising(intermediates: list[np.ndarray], truth: np.ndarray, tool: np.ndarray, every: int = 2) -> plt.Figure:
    """World-frame plans at every ``every``-th DDIM step and the last (x-y, cm around the tool), with the true arc."""
    shown = sorted({*range(0, len(intermediates), every), len(intermediates) - 1})
    fig, axes = plt.subplots(1, len(shown), figsize=(2.3 * len(shown), 2.7), sharex=True, sharey=True)
    for ax, k in zip(axes, shown, strict=True):
        plan = intermediates[k]
        ax.plot(100 * (truth[:, 0] - tool[0]), 100 * (truth[:, 1] - tool[1]), color="0.6", lw=2, label="true arc")
        points = ax.scatter(
            100 * (plan[:, 0] - tool[0]),
            100 * (plan[:, 1] - tool[1]),
            c=np.arange(1, len(plan) + 1),
            s=10,
            cmap="viridis",
            zorder=3,
        )
        ax.plot(0, 0, marker="o", color="#ff7a1a", ls="none", label="tool")
        ax.set_title("noise" if k == 0 else f"step {k}", fontsize=9)
        ax.set_xlabel("x (cm)")
    axes[0].set_ylabel("y (cm) from the tool")
    axes[-1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.colorbar(points, ax=list(axes), fraction=0.02, pad=0.01, label="planned state (1 = next)")
    return fig


def plot_training_log(log: pd.DataFrame) -> plt.Figure:
    """Training and validation loss per epoch, and the closed-loop rollout score when it was logged."""
    has_rollout = "rollout_AHF" in log
    fig, axes = plt.subplots(1, 2 if has_rollout else 1, figsize=(10 if has_rollout else 5, 3.4), squeeze=False)
    ax = axes[0, 0]
    ax.plot(log["epoch"], log["train_loss"], marker="o", label="train (online model)")
    ax.plot(log["epoch"], log["val_loss"], marker="o", label="validation (EMA model)")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("denoising loss (MSE of the predicted target)")
    ax.legend(fontsize=8)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if has_rollout:
        rolled = log[log["rollout_AHF"].notna()]  # the epochs that were rolled out
        ax = axes[0, 1]
        ax.plot(rolled["epoch"], rolled["rollout_AHF"], marker="o", color="#d1242f", label="AHF (N)")
        ax.set_xlabel("epoch (rolled out)")
        ax.set_xlim(axes[0, 0].get_xlim())
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("val rollout AHF (N)")
        twin = ax.twinx()
        twin.plot(rolled["epoch"], rolled["rollout_SuR"], marker="s", color="0.3", label="SuR (%)")
        twin.set_ylabel("val rollout SuR (%)")
        twin.set_ylim(-5, 105)
        lines = ax.get_lines() + twin.get_lines()
        # above the panel, where no point of either axis can be
        ax.legend(
            lines,
            [line.get_label() for line in lines],
            fontsize=8,
            loc="lower center",
            bbox_to_anchor=(0.5, 1.0),
            ncol=2,
            frameon=False,
        )
    fig.tight_layout()
    return fig


def plot_cross_attention(weights: list[np.ndarray], labels: list[str]) -> plt.Figure:
    """Mean cross-attention over force tokens (newest on the right) per decoder level and window group.

    ``weights``: one (levels, K) array per group of windows, ``labels`` their names. Every map shares one
    colour scale (0 to the largest weight of any), so a colour means the same weight in each.
    """
    fig, axes = plt.subplots(1, len(weights), figsize=(4.2 * len(weights), 2.8), squeeze=False)
    top = max(float(np.max(w)) for w in weights)
    for ax, w, label in zip(axes[0], weights, labels, strict=True):
        k = w.shape[1]
        image = ax.imshow(w, aspect="auto", cmap="magma", vmin=0.0, vmax=top)
        ax.set_xticks(range(k), [f"-{(k - 1 - i) * 0.1:.1f}" for i in range(k)], fontsize=7)
        ax.set_yticks(range(w.shape[0]), [f"TCM {i + 1}" for i in range(w.shape[0])], fontsize=8)
        ax.set_xlabel("force reading age (s)")
        ax.set_title(label, fontsize=9)
        fig.colorbar(image, ax=ax, fraction=0.046)
    fig.tight_layout()
    return fig


def plot_sampler_spread(table: pd.DataFrame) -> plt.Figure:
    """Per sampler (``table``'s ``sampler`` column): how far its plans move across starting noises
    (``spread_mm``) and how far they sit from the demonstrations (``error_mm``), side by side."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    colours = ["#9ecae1" if "DDIM" in name else "#1f77b4" for name in table["sampler"]]
    spread = f"spread across {int(table['draws'].iloc[0])} starting noises (mm)"
    panels = (("spread_mm", spread), ("error_mm", "distance from the label (mm)"))
    for ax, (key, title) in zip(axes, panels, strict=True):
        bars = ax.bar(table["sampler"], table[key], color=colours)
        ax.bar_label(bars, fmt="%.1f", fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.set_ylim(0, 1.2 * float(table[key].max()))
        ax.tick_params(axis="x", labelsize=8, rotation=15)
    fig.tight_layout()
    return fig


def plot_from_scratch(losses: list[float], episodes: dict[str, pd.DataFrame]) -> plt.Figure:
    """Notebook 02's from-scratch planner: its training loss per optimiser step (with a running mean),
    and every planner's mean harmful force per episode (a dot each, filled where the episode succeeded,
    the bar at the planner's mean) on the same scenarios. No 20 N line: the success limit bounds an
    episode's peak harmful force, not the mean plotted here."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.6), gridspec_kw={"width_ratios": [1, 1.3]})
    steps = np.arange(len(losses))
    left.plot(steps, losses, color="0.75", lw=0.8, label="per step")
    window = max(1, len(losses) // 20)
    running = pd.Series(losses).rolling(window, min_periods=1).mean()
    left.plot(steps, running, color="#1f77b4", label=f"running mean of {window}")
    left.set(yscale="log", xlabel="optimiser step", ylabel="denoising loss (normalised units²)")
    left.legend(fontsize=8)
    rng = np.random.default_rng(0)  # the dots' horizontal jitter only
    for i, table in enumerate(episodes.values()):
        harmful = table["mean_harmful"].to_numpy(dtype=float)
        succeeded = table["success"].to_numpy(dtype=bool)
        x = i + rng.uniform(-0.15, 0.15, len(harmful))
        right.scatter(x[succeeded], harmful[succeeded], color="#2ca02c", s=22, zorder=3)
        right.scatter(x[~succeeded], harmful[~succeeded], facecolor="none", edgecolor="#d1242f", s=22, zorder=3)
        right.hlines(harmful.mean(), i - 0.3, i + 0.3, color="black", lw=2)
    right.scatter([], [], color="#2ca02c", s=22, label="episode succeeded")
    right.scatter([], [], facecolor="none", edgecolor="#d1242f", s=22, label="episode failed")
    right.set_xticks(range(len(episodes)), [name.replace(", ", ",\n") for name in episodes], fontsize=8)
    right.set_ylabel("mean harmful force per episode (N)")
    right.set_ylim(bottom=0)
    right.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig

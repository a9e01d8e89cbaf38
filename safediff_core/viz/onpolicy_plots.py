"""Figures of notebook 07: the distribution shift of a closed loop, and training with on-policy data."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import MaxNLocator


def plot_target_deviations(deviations: dict[str, np.ndarray], limit_mm: float | None = None) -> plt.Figure:
    """Histograms (share of ticks, log scale) of the executed target's distance from the oracle's safe
    target, in mm, with the impedance controller's force at that distance on a second axis.
    ``limit_mm`` (default: the 99.5th percentile of all sets, up to the next 5 mm) ends the x axis;
    farther ticks fall in the last bin."""
    if limit_mm is None:
        every = 1e3 * np.concatenate([np.asarray(v, dtype=float) for v in deviations.values()])
        limit_mm = max(5.0, 5.0 * np.ceil(np.percentile(every, 99.5) / 5.0)) if len(every) else 60.0
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    bins = np.linspace(0.0, limit_mm, 61)
    for label, values in deviations.items():
        mm = np.clip(1e3 * values, 0.0, limit_mm)
        weights = np.full(len(mm), 1.0 / max(1, len(mm)))
        label = f"{label} (median {np.median(mm):.1f} mm)"
        ax.hist(mm, bins=bins, weights=weights, histtype="step", lw=1.6, label=label)
    ax.set_yscale("log")
    ax.set_xlabel("executed target - oracle's safe target (mm)")
    ax.set_ylabel("share of ticks")
    top = ax.secondary_xaxis("top", functions=(lambda mm: 3.0 * mm, lambda n: n / 3.0))
    top.set_xlabel("force the impedance controller makes of it at K = 3000 N/m (N)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_training_comparison(
    logs: dict[str, pd.DataFrame], first_epochs: Mapping[str, int] | None = None
) -> plt.Figure:
    """Validation loss and validation-rollout AHF per epoch, one line per training run (its rolled-out
    epochs only on the right, titled as the dots they are when every run was rolled out once).
    ``first_epochs``: the epoch a run's first counts as, for a run that continues another (a DAgger round
    continues the model its episodes came from)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    most_rolled = 0
    for label, log in logs.items():
        epoch = log["epoch"] + (first_epochs or {}).get(label, 0)
        axes[0].plot(epoch, log["val_loss"], marker="o", label=label)
        if "rollout_AHF" in log:
            rolled = log["rollout_AHF"].notna()
            most_rolled = max(most_rolled, int(rolled.sum()))
            axes[1].plot(epoch[rolled], log.loc[rolled, "rollout_AHF"], marker="o", label=label)
    if most_rolled == 1:  # a dot is not a curve: say so where it is drawn
        axes[1].set_title("one rolled-out epoch per run: where each ended, not a trend", fontsize=9)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("validation loss (each method's own)")
    axes[1].set_ylabel("validation rollout AHF (N)")
    for ax in axes:
        ax.set_xlabel("epoch")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig

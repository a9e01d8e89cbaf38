"""Bar charts of the benchmark table: one panel per metric, methods side by side, 95% intervals."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from safediff_core.benchmark import SHORT_LABELS


def plot_benchmark_bars(
    long: pd.DataFrame,
    metrics: tuple[str, ...] = ("SuR", "AHF", "MHF", "SaR95@10", "SaR80@10"),
    paper: pd.DataFrame | None = None,
) -> plt.Figure:
    """``long`` from :func:`safediff_core.benchmark.benchmark_table`; ``paper`` (optional) adds the
    paper's value of each (method, split) as a black tick, labelled as the paper's."""
    splits = sorted(long["split"].unique())
    methods = list(dict.fromkeys(long["method"]))
    fig, axes = plt.subplots(len(splits), len(metrics), figsize=(3.1 * len(metrics), 2.9 * len(splits)), squeeze=False)
    colours = plt.cm.tab10(np.arange(len(methods)) % 10)
    for r, split in enumerate(splits):
        for c, metric in enumerate(metrics):
            ax = axes[r, c]
            rows = long[(long["split"] == split) & (long["metric"] == metric)].set_index("method")
            x = np.arange(len(methods))
            value = np.array([rows["value"].get(m, np.nan) for m in methods])
            low = np.array([rows["low"].get(m, np.nan) for m in methods])
            high = np.array([rows["high"].get(m, np.nan) for m in methods])
            err = np.nan_to_num(np.vstack([value - low, high - value]))
            ax.bar(x, np.nan_to_num(value), color=colours, yerr=err, capsize=2)
            if paper is not None:
                ref = paper[paper["split"] == split].set_index("method")
                if metric in ref.columns:
                    marks = [ref[metric].get(m, np.nan) for m in methods]
                    ax.scatter(x, marks, marker="_", s=200, color="black", zorder=3, label="paper")
            ax.set_xticks(x, [SHORT_LABELS.get(m, m) for m in methods], rotation=60, ha="right", fontsize=7)
            ax.set_title(f"{metric} · {split}", fontsize=9)
            ax.set_ylabel("%" if metric.startswith(("SuR", "SaR")) else "N", fontsize=8)
    if paper is not None:
        axes[0, 0].legend(
            handles=axes[0, 0].collections[:1], labels=["paper's value (Table 1)"], fontsize=7, loc="upper right"
        )
    fig.tight_layout()
    return fig

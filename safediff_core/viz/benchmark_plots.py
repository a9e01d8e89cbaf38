"""Bar charts of the benchmark table: one panel per metric, methods side by side, 95% intervals."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from safediff_core.studies.paper_tables import paper_table1
from safediff_core.task.methods import SHORT_LABELS
from safediff_core.task.splits import TEST_SPLITS
from safediff_core.viz.style import method_colours

OUTLIER_RATIO = 3.0
"""A force panel whose tallest bar (with its interval) is this many times the next one's is cut at
1.6 times the next one: the tall bar keeps its value as a label, the others stay readable."""


def _force_panel_top(tops: np.ndarray) -> tuple[float | None, int | None]:
    """The y limit of a force panel and the index of the bar it cuts (``None``, ``None``: no cut)."""
    finite = np.sort(tops[np.isfinite(tops)])
    if len(finite) < 2 or finite[-2] <= 0 or finite[-1] < OUTLIER_RATIO * finite[-2]:
        return None, None
    return 1.6 * finite[-2], int(np.nanargmax(tops))


VALUE_LABEL_GAP_PT = 4.0
"""How far above the highest of a bar's top, its interval's cap and the paper's mark its value is printed
(points): clear of the cap and of the mark, which sits on the bar's centre so that it is that bar's."""


def _label_bars(ax, x: np.ndarray, tops: np.ndarray, texts: list[str], skip: int | None = None) -> None:
    """Each bar's value centred above ``tops`` (its own highest mark) by :data:`VALUE_LABEL_GAP_PT`."""
    for i, (xi, top, text) in enumerate(zip(x, np.nan_to_num(tops), texts, strict=True)):
        if i != skip:
            ax.annotate(text, (xi, top), xytext=(0, VALUE_LABEL_GAP_PT), textcoords="offset points",
                        ha="center", va="bottom", fontsize=6)  # fmt: skip


def plot_benchmark_bars(
    long: pd.DataFrame,
    metrics: tuple[str, ...] = ("SuR", "AHF", "MHF", "SaR95@10", "SaR80@10"),
    paper: pd.DataFrame | None = None,
    labels: Mapping[str, str] | None = None,
) -> plt.Figure:
    """``long`` from :func:`safediff_core.studies.table1.benchmark_table`; ``paper`` (optional) adds the
    paper's value of each (method, split) as a white diamond on its bar's centre, labelled as the paper's
    (a mark that cannot be read as an interval's cap). ``labels``: tick labels of keys that are not
    methods (a Table 2 recipe); methods get their short names. Every bar carries its value, printed above
    its cap and mark; a force panel with one bar :data:`OUTLIER_RATIO` times the rest is cut above the
    others, the cut bar's value printed."""
    splits = sorted(long["split"].unique())
    methods = list(dict.fromkeys(long["method"]))
    names = [(labels or {}).get(m, SHORT_LABELS.get(m, m)) for m in methods]
    fig, axes = plt.subplots(len(splits), len(metrics), figsize=(3.1 * len(metrics), 2.9 * len(splits)), squeeze=False)
    colours = list(method_colours(methods).values())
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
            percent = metric.startswith(("SuR", "SaR"))
            marks = np.full(len(methods), np.nan)
            if paper is not None:
                ref = paper[paper["split"] == split].set_index("method")
                if metric in ref.columns:
                    marks = np.array([ref[metric].get(m, np.nan) for m in methods], dtype=float)
                    ax.scatter(  # on its bar's centre: whose value it is cannot be mistaken
                        x,
                        marks,
                        marker="D",
                        s=18,
                        facecolor="white",
                        edgecolor="black",
                        lw=1.0,
                        zorder=3,
                    )
            # The value on every bar, so a panel where every method scores 0 still reads as a result
            # ("n/a": the metric is undefined for that method, e.g. a SaR with no successful episode).
            texts = ["n/a" if np.isnan(v) else f"{v:.0f}" if percent else f"{v:.1f}" for v in value]
            tops = np.fmax(np.fmax(high, value), marks)  # what a bar's label must clear
            if percent:
                _label_bars(ax, x, tops, texts)
                ax.set_ylim(0, 115 if np.nanmax(np.concatenate([tops, [0.0]])) <= 101 else 125)
            else:
                top, cut = _force_panel_top(np.fmax(high, value))
                if cut is None:  # room above the tallest bar, interval or paper mark for its label
                    _label_bars(ax, x, tops, texts)
                    ax.set_ylim(0, 1.22 * np.nanmax(np.concatenate([tops, [1.0]])))
                else:
                    _label_bars(ax, x, tops, texts, skip=cut)
                    ax.set_ylim(0, top)
                    ax.text(
                        x[cut],
                        0.97 * top,
                        f"{texts[cut]} ↑",
                        ha="center",
                        va="top",
                        fontsize=6,
                        bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.5},
                    )
            ax.set_xticks(x, names, rotation=60, ha="right", fontsize=7)
            ax.set_title(f"{metric} · {split}", fontsize=9)
            ax.set_ylabel("%" if percent else "N", fontsize=8)
    if paper is not None:  # above the panels, where it covers no bar or label
        handle = Line2D([], [], marker="D", ls="", markerfacecolor="white", markeredgecolor="black")
        fig.legend(handles=[handle], labels=["paper's value (Table 1)"], fontsize=8, loc="upper center", frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.95) if paper is not None else (0, 0, 1, 1))
    return fig


def plot_disturbance_traces(
    traces: dict[str, pd.DataFrame],
    windows: tuple[np.ndarray, np.ndarray],
    first_tick_s: float = 0.1,
    limit_n: float = 20.0,
) -> plt.Figure:
    """Harmful force over time under the periodic push, one panel per method (shared axes): each push
    shaded from its onset to its end (``windows``, from ``studies.disturbance.push_windows``), its
    first policy tick (exempt from the peak under reading b) darker, the 20 N limit dashed and the
    door angle on a twin axis (the paper's appendix figure)."""
    onsets, ends = windows
    fig, axes = plt.subplots(len(traces), 1, figsize=(8, 1.5 * len(traces) + 0.6), sharex=True, squeeze=False)
    for ax, (label, trace) in zip(axes[:, 0], traces.items(), strict=True):
        for onset, end in zip(onsets, ends, strict=True):
            ax.axvspan(onset, end, color="0.9", lw=0)
            ax.axvspan(onset, min(end, onset + first_tick_s), color="0.75", lw=0)
        ax.plot(trace["t"], trace["harmful_force"], color="tab:red", lw=1.4)
        ax.axhline(limit_n, color="black", ls="--", lw=0.8)
        ax.set_ylabel("N", fontsize=8)
        ax.set_title(label, fontsize=9, loc="left")
        angle = ax.twinx()
        angle.plot(trace["t"], trace["door_angle_deg"], color="tab:blue", ls=":", lw=1.0)
        angle.set_ylim(0, 45)
        angle.set_ylabel("door (deg)", fontsize=7, color="tab:blue")
        angle.tick_params(labelsize=7)
    axes[0, 0].set_xlim(0, max(float(trace["t"].max()) for trace in traces.values()))  # not the pushes' horizon
    axes[-1, 0].set_xlabel(
        "time (s); shaded: pushes (darker: first policy tick), black dashed: 20 N, blue: door angle (deg)"
    )
    fig.tight_layout()
    return fig


def plot_recovery(recovery: dict[str, pd.Series], margin_n: float = 2.0) -> plt.Figure:
    """Share of pushes recovered from (harmful force back within ``margin_n`` of the episode's pre-push
    level) against the time since the push ended, one step curve per method (keys of
    :data:`SHORT_LABELS`). A push never recovered from before the next is censored: the curve stops
    short of 100% by that share, instead of the push silently dropping out as it would from a box plot
    of the recovered ones."""
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    colours = method_colours(recovery)
    horizon = max((float(s.max()) for s in recovery.values() if s.notna().any()), default=1.0)
    for key, series in recovery.items():
        if not len(series):
            continue
        times = np.sort(series.dropna().to_numpy())
        share = 100.0 * np.arange(1, len(times) + 1) / len(series)
        never = 100.0 * float(series.isna().mean())
        ax.step(
            np.concatenate([[0.0], times, [horizon]]),
            np.concatenate([[0.0], share, share[-1:] if len(share) else [0.0]]),
            where="post",
            color=colours[key],
            lw=1.6,
            label=f"{SHORT_LABELS.get(key, key)} ({never:.0f}% never)",
        )
    ax.set_xlabel("time since the push ended (s)")
    ax.set_ylabel(f"pushes back within {margin_n:g} N\nof the pre-push level (%)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    return fig


def plot_ours_vs_paper(
    long: pd.DataFrame, paper: pd.DataFrame, metrics: tuple[str, ...] = ("SuR", "AHF")
) -> plt.Figure:
    """Our value (with its 95% interval) against the paper's, one point per (method, split) the paper
    reports; the diagonal is agreement. ``long``: Table 1 in long form; ``paper``: :func:`paper_table1`."""
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.6 * len(metrics) + 2.0, 3.6), squeeze=False)
    reference = paper.set_index(["method", "split"])
    colours = method_colours(long["method"])
    for ax, metric in zip(axes[0], metrics, strict=True):
        rows = long[(long["metric"] == metric)].set_index(["method", "split"])
        shared = [key for key in rows.index if key in reference.index]
        for method, split in shared:
            ours = rows.loc[(method, split)]
            ax.errorbar(
                reference.loc[(method, split), metric],
                ours["value"],
                yerr=[[ours["value"] - ours["low"]], [ours["high"] - ours["value"]]],
                fmt="o" if split == "test_seen" else "s",
                mfc=colours[method] if split == "test_seen" else "white",
                color=colours[method],
                capsize=2,
                label=f"{SHORT_LABELS.get(method, method)} · {split.replace('test_', '')}",
            )
        limits = [0, max(ax.get_xlim()[1], ax.get_ylim()[1])]
        ax.plot(limits, limits, color="0.6", ls="--", lw=0.8)
        ax.set_xlabel(f"paper's {metric}")
        ax.set_ylabel(f"our {metric} [95% interval]")
        ax.set_title(metric, fontsize=10)
    axes[0, -1].legend(
        fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), title="filled: seen, open: unseen", title_fontsize=7
    )
    fig.tight_layout()
    return fig


def plot_shift_ablation(long: pd.DataFrame, home: dict[str, dict[str, float]], labels: dict[str, str]) -> plt.Figure:
    """The per-shift ablation (``safediff_core.studies.table2.shift_ablation``): per model (column) and
    metric (row), each condition's value with its 95% interval; the dashed line is the same model on
    the main simulator's ``test_seen`` (``home[recipe][metric]``)."""
    recipes = list(dict.fromkeys(long["recipe"]))
    conditions = list(dict.fromkeys(long["condition"]))
    metrics = ("AHF", "SuR")
    fig, axes = plt.subplots(
        len(metrics),
        len(recipes),
        figsize=(5.2 * len(recipes), 2.2 + 0.75 * len(conditions)),
        squeeze=False,
        sharey=True,
    )
    y = np.arange(len(conditions))
    for c, recipe in enumerate(recipes):
        for r, metric in enumerate(metrics):
            ax = axes[r, c]
            rows = long[(long["recipe"] == recipe) & (long["metric"] == metric)].set_index("condition")
            value = rows["value"].reindex(conditions).to_numpy()
            err = np.nan_to_num(
                np.vstack([value - rows["low"].reindex(conditions), rows["high"].reindex(conditions) - value])
            )
            ax.errorbar(value, y, xerr=err, fmt="o", color="tab:blue", capsize=3)
            ax.axvline(home[recipe][metric], color="black", ls="--", lw=1, label="main simulator, test_seen")
            ax.set_yticks(y, conditions, fontsize=8)
            ax.invert_yaxis()
            ax.set_xlabel(f"{metric} ({'%' if metric == 'SuR' else 'N'})")
            ax.set_title(f"{labels.get(recipe, recipe)} · {metric}", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def plot_seed_table(rows: list[dict], metrics: tuple[str, ...] = ("SuR", "AHF")) -> plt.Figure:
    """The seed table (:mod:`safediff_core.studies.seed_table`) per split and metric: one dot per
    training seed with its 95% scenario-bootstrap interval, a bar at the mean across seeds, and the
    paper's value as a black tick (calm tables only: the paper's Table 1 is calm); V+T with its force
    ablated is a bar of its own in a shade of V+T's colour. The spread of the dots is what one training
    run cannot show."""
    flat = pd.DataFrame(rows)
    if "force_ablation" in flat:
        ablated = flat["force_ablation"].notna()
        flat.loc[ablated, "method"] = flat.loc[ablated, "method"] + "+force " + flat.loc[ablated, "force_ablation"]
    splits = [s for s in TEST_SPLITS if s in set(flat["split"])]
    methods = list(dict.fromkeys(flat["method"]))
    colours = method_colours(methods)
    calm = "disturbance_kind" not in flat or flat["disturbance_kind"].isna().all()
    paper = paper_table1().set_index(["method", "split"]) if calm else None
    fig, axes = plt.subplots(len(splits), len(metrics), figsize=(4.2 * len(metrics), 3.2 * len(splits)), squeeze=False)
    for r, split in enumerate(splits):
        for c, metric in enumerate(metrics):
            ax = axes[r, c]
            for i, method in enumerate(methods):
                runs = flat[(flat["split"] == split) & (flat["method"] == method)]
                values = runs[metric].to_numpy(float)
                ax.bar(i, np.nanmean(values), color=colours[method], alpha=0.35, width=0.7)
                offsets = np.linspace(-0.2, 0.2, len(runs)) if len(runs) > 1 else np.zeros(1)
                for dx, (_, run) in zip(offsets, runs.iterrows(), strict=True):
                    low, high = run[f"{metric}_ci"]
                    ax.errorbar(
                        i + dx,
                        run[metric],
                        yerr=[[run[metric] - low], [high - run[metric]]],
                        fmt="o",
                        ms=3,
                        color=colours[method],
                        capsize=1.5,
                        lw=0.8,
                    )
                if paper is not None and (method, split) in paper.index:
                    ax.scatter(i, paper.loc[(method, split), metric], marker="_", s=220, color="black", zorder=3)
            labels = [" ".join([SHORT_LABELS.get(m.split("+")[0], m), *m.split("+")[1:]]) for m in methods]
            ax.set_xticks(range(len(methods)), labels, rotation=60, ha="right")
            ax.tick_params(axis="x", labelsize=7)
            percent = metric.startswith(("SuR", "SaR"))
            if percent:
                ax.set_ylim(0, 105)
            ax.set_ylabel("%" if percent else "N", fontsize=8)
            ax.set_title(f"{metric} · {split}", fontsize=9)
    handles = [
        plt.Line2D([], [], marker="o", ls="", color="grey", label="one training seed, 95% scenario interval"),
        plt.Rectangle((0, 0), 1, 1, color="grey", alpha=0.35, label="mean across seeds"),
    ]
    if paper is not None:
        handles.append(plt.Line2D([], [], marker="_", ms=12, ls="", color="black", label="the paper's value (Table 1)"))
    fig.legend(handles=handles, fontsize=8, loc="upper center", ncol=len(handles), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return fig


AXIS_LABELS = {
    "execute": "planned states executed per plan",
    "lean_n": "lean on the tool (N)",
    "arm_stiffness": "arm stiffness (N/m)",
    "grasp_shift_mm": "grasp shift along the handle (mm)",
}
"""x-axis label of each calibration-study axis."""


def plot_calibration_axis(rows: list[dict], axis: str = "execute", training: str = "shipped") -> plt.Figure:
    """The tactile-calibration study along ``axis`` (:mod:`safediff_core.studies.calibration`): SuR and
    AHF of every variant against the axis value with 95% scenario-bootstrap intervals (the references
    once, the learned variants trained as ``training`` for each training seed), and the V+T - V gap per seed.
    A force ablation is drawn dashed in its method's colour."""
    flat = pd.DataFrame(rows)
    flat = flat[(flat["axis"] == axis) & ((flat["training"] == "") | (flat["training"] == training))]
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.8))
    colours = method_colours(dict.fromkeys(flat["method"]))
    for (_, seed), group in flat.groupby(["variant", "train_seed"], sort=False, dropna=False):
        group = group.sort_values("value")
        method, ablation = group["method"].iloc[0], group["force_ablation"].iloc[0]
        ablated = isinstance(ablation, str)
        label = SHORT_LABELS.get(method, method) + (f", force {ablation}" if ablated else "")
        label += "" if pd.isna(seed) else f" (seed {int(seed)})"
        for ax, metric in zip(axes[:2], ("SuR", "AHF"), strict=True):
            lows = np.array([ci[0] for ci in group[f"{metric}_ci"]])
            highs = np.array([ci[1] for ci in group[f"{metric}_ci"]])
            colour = colours[method]
            style = {"marker": "o", "ms": 3, "ls": "--" if ablated else "-", "color": colour}
            ax.plot(group["value"], group[metric], label=label, **style)
            ax.fill_between(group["value"], lows, highs, color=colour, alpha=0.08)
    learned = flat[(flat["training"] == training) & flat["force_ablation"].isna()]
    for seed, group in learned.groupby("train_seed"):
        vt = group[group["method"] == "safediff"].set_index("value")
        v = group[group["method"] == "safediff_v"].set_index("value")
        common = sorted(set(vt.index) & set(v.index))
        if common:
            ahf_gap = v.loc[common, "AHF"] - vt.loc[common, "AHF"]
            sur_gap = vt.loc[common, "SuR"] - v.loc[common, "SuR"]
            axes[2].plot(common, sur_gap, "o-", label=f"SuR gap, seed {int(seed)}")
            axes[2].plot(common, ahf_gap, "s--", label=f"AHF gap (N), seed {int(seed)}")
    axes[2].axhline(0.0, color="grey", lw=0.8)
    titles = ("success rate (%)", "mean harmful force (N)", "V+T ahead of V: SuR points, AHF newtons")
    for ax, title in zip(axes, titles, strict=True):
        ax.set_xlabel(AXIS_LABELS.get(axis, axis))
        ax.set_title(title, fontsize=9)
        if axis == "execute":
            ax.set_xscale("log", base=2)
        ax.set_xticks(sorted(flat["value"].unique()), [str(v) for v in sorted(flat["value"].unique())])
    axes[0].set_ylim(0, 105)
    axes[1].legend(fontsize=6, loc="upper left")
    axes[2].legend(fontsize=6)
    fig.tight_layout()
    return fig


def plot_force_reactive(rows: list[dict], split: str, scenario_seed: int) -> plt.Figure:
    """The force-reactive study on ``split`` at base seed ``scenario_seed``
    (:mod:`safediff_core.studies.force_reactive`): calm AHF, SuR under the lean (reading b) and AHF under
    it, for each planner (by labels: the learned ones trained on each demonstrator's labels, V+T also
    with its force replaced; the references), a bar at the mean over training seeds and a dot per seed."""
    from safediff_core.task.methods import METHODS

    table = pd.DataFrame([r for r in rows if r["split"] == split and r["scenario_seed"] == scenario_seed])
    table = table[table["condition"].isin(("calm", "lean"))]
    table["force_ablation"] = table["force_ablation"].fillna("measured")

    def name(row) -> str:
        label = SHORT_LABELS.get(row["method"], row["method"])
        label += "" if row["force_ablation"] == "measured" else f"\n({row['force_ablation']} force)"
        label += " †" if row["method"] in METHODS and METHODS[row["method"]].privileged else ""
        return label if row["labels"] == "references" else f"{label}\n[{row['labels']}]"

    table["planner"] = table.apply(name, axis=1)
    planners = list(dict.fromkeys(table["planner"]))
    colours = method_colours(dict.fromkeys(table["method"]))
    panels = (
        ("calm", "AHF", "calm AHF (N)"),
        ("lean", "SuR", "lean SuR, reading (b) (%)"),
        ("lean", "AHF", "lean AHF (N)"),
    )
    fig, axes = plt.subplots(1, 3, figsize=(4.6 * 3, 3.8))
    for ax, (condition, metric, title) in zip(axes, panels, strict=True):
        cells = table[table["condition"] == condition]
        for i, planner in enumerate(planners):
            mine = cells[cells["planner"] == planner]
            if mine.empty:
                continue
            colour = colours[mine["method"].iloc[0]]
            hatch = None if mine["force_ablation"].iloc[0] == "measured" else "//"
            ax.bar(i, mine[metric].mean(), color=colour, alpha=0.55, hatch=hatch, edgecolor=colour)
            ax.plot([i] * len(mine), mine[metric], "o", color=colour, ms=4)
            mean = mine[metric].mean()
            text = f"{mean:.1f}" if metric == "SuR" else f"{mean:.2f}"
            ax.annotate(
                text, (i, mine[metric].max()), textcoords="offset points", xytext=(0, 3), ha="center", fontsize=7
            )
        ax.set_xticks(range(len(planners)), planners, fontsize=7, rotation=60, ha="right")
        ax.set_title(title, fontsize=9)
    fig.suptitle(
        f"The force-reactive study on {split} (base seed {scenario_seed}): bars are the mean over training seeds, "
        "dots the seeds; † privileged",
        fontsize=9,
    )
    fig.tight_layout()
    return fig

"""Table 1 of our benchmark: every method on the same scenarios, with bootstrap intervals and claims.

Notebook 04 calls these; they only aggregate saved traces (``evaluate`` produced them), so a table
is always recomputable from ``artifacts/<profile>/eval``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from safediff_core.task.methods import METHOD_LABELS
from safediff_core.task.metrics import MetricsConfig, metrics_from_episodes, metrics_over_draws, summarize_episodes

TABLE_COLUMNS = ("SuR", "AHF", "MHF", "SaR95@5", "SaR80@5", "SaR95@10", "SaR80@10", "SaR95@15", "SaR80@15")
"""The paper's Table 1 columns, plus SaR at 15 N (the text names that threshold once)."""


def bootstrap_intervals(
    traces: pd.DataFrame, resamples: int = 1000, seed: int = 0, config: MetricsConfig | None = None
) -> pd.DataFrame:
    """95% percentile intervals of every metric, resampling scenarios (episodes) with replacement.

    Returns one row per metric with ``value`` (on all episodes), ``low`` and ``high``. A SaR that is
    undefined in a resample (no success in it) is left out of that metric's interval.
    """
    config = config or MetricsConfig()
    episodes = summarize_episodes(traces, config).reset_index(drop=True)
    point = metrics_from_episodes(episodes, config)
    rng = np.random.default_rng(seed)
    n = len(episodes)
    draws = np.stack([rng.integers(0, n, n) for _ in range(resamples)]) if resamples else np.empty((0, n), int)
    resampled = metrics_over_draws(episodes, draws, config)
    rows = []
    for key in TABLE_COLUMNS:
        values = resampled[key]
        values = values[~np.isnan(values)]
        low, high = np.percentile(values, [2.5, 97.5]) if len(values) else (np.nan, np.nan)
        rows.append({"metric": key, "value": float(point[key]), "low": float(low), "high": float(high)})
    return pd.DataFrame(rows)


def interval_scores(traces: pd.DataFrame, metrics: tuple[str, ...], strict_success: bool = False) -> dict:
    """``metrics`` of ``traces`` with their 95% scenario-bootstrap intervals, as a flat record:
    ``<metric>`` (the value on all episodes) and ``<metric>_ci`` ([low, high]). ``SuR`` is the paper's
    reading of the success rule (under a disturbance, reading (b): each push's first tick exempt from the
    peak); ``strict_success`` adds ``SuR_a``, reading (a), where every state counts."""
    intervals = bootstrap_intervals(traces).set_index("metric")
    out = {}
    for key in metrics:
        out[key] = float(intervals.loc[key, "value"])
        out[f"{key}_ci"] = [float(intervals.loc[key, "low"]), float(intervals.loc[key, "high"])]
    if strict_success:
        strict = bootstrap_intervals(traces, config=MetricsConfig(impulse_exempt=False)).set_index("metric")
        out["SuR_a"] = float(strict.loc["SuR", "value"])
        out["SuR_a_ci"] = [float(strict.loc["SuR", "low"]), float(strict.loc["SuR", "high"])]
    return out


def interval_cell(row: dict, key: str, digits: int) -> str:
    """``value [low, high]`` of a flat record's ``key`` (as :func:`interval_scores` writes it)."""
    low, high = row[f"{key}_ci"]
    return f"{row[key]:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def readings_cells(row: dict) -> str:
    """The markdown cells ``SuR (a) | SuR (b) | AHF | MHF`` of a record with ``strict_success`` scores."""
    return " | ".join(interval_cell(row, k, d) for k, d in (("SuR_a", 0), ("SuR", 0), ("AHF", 2), ("MHF", 1)))


def benchmark_table(
    traces: dict[tuple[str, str], pd.DataFrame],
    resamples: int = 1000,
    seed: int = 0,
    names: tuple[str, str] = ("method", "split"),
    metrics: tuple[str, ...] | None = None,
    config: MetricsConfig | None = None,
) -> pd.DataFrame:
    """Long table: one row per (key, metric) with value and 95% interval; ``names`` are the columns of
    the two parts of each key (Table 1: method and split; Table 2: recipe and cell), ``metrics`` the
    metrics kept (all when ``None``), ``config`` the metrics' definitions (default: the paper's)."""
    parts = []
    for (first, second), trace in traces.items():
        part = bootstrap_intervals(trace, resamples, seed, config)
        if metrics is not None:
            part = part[part["metric"].isin(metrics)]
        part.insert(0, names[1], second)
        part.insert(0, names[0], first)
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def wide_with_intervals(long: pd.DataFrame, digits: int = 2) -> pd.DataFrame:
    """``value [low, high]`` strings, one row per (method, split), for a readable markdown table."""
    text = long.assign(
        cell=[
            f"{v:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]" if np.isfinite(v) else "n/a"
            for v, lo, hi in zip(long["value"], long["low"], long["high"], strict=True)
        ]
    )
    wide = text.pivot_table(index=["split", "method"], columns="metric", values="cell", aggfunc="first")
    return wide[[c for c in TABLE_COLUMNS if c in wide.columns]].reset_index()


def paired_differences(
    traces: pd.DataFrame,
    reference: pd.DataFrame,
    metrics: tuple[str, ...] = ("SuR", "AHF"),
    resamples: int = 1000,
    seed: int = 0,
) -> dict[str, float | list[float]]:
    """Each of ``metrics`` of ``traces`` minus ``reference``'s (the same scenarios, by episode index),
    ``d<metric>`` and its 95 % interval ``d<metric>_ci`` from one set of scenario resamples shared by
    both: a hard door is hard for both, so the scenario-to-scenario spread cancels in the difference."""
    mine, theirs = summarize_episodes(traces), summarize_episodes(reference)
    if mine["episode"].tolist() != theirs["episode"].tolist():
        raise ValueError("a paired comparison needs the same scenarios on both sides")
    n = len(mine)
    draws = np.vstack([np.arange(n)[None, :], np.random.default_rng(seed).integers(0, n, (resamples, n))])
    a, b = metrics_over_draws(mine, draws), metrics_over_draws(theirs, draws)
    out: dict[str, float | list[float]] = {}
    for key in metrics:
        delta = a[key] - b[key]
        out[f"d{key}"] = float(delta[0])
        out[f"d{key}_ci"] = [float(v) for v in np.percentile(delta[1:], [2.5, 97.5])]
    return out


def claim_verdict(difference: tuple[float, float, float], lower_is_better: bool) -> tuple[bool, bool]:
    """(holds, clearly) of "ours is better" from the paired difference ours - theirs, (value, low, high):
    it holds when the difference points the better way, clearly when its 95 % interval does too (clear of 0)."""
    value, low, high = difference
    if lower_is_better:
        return bool(value < 0), bool(high < 0)
    return bool(value > 0), bool(low > 0)


CLEARLY = "clearly (paired 95% interval clear of 0)"
"""The claims tables' column: the paired interval of the difference, not two intervals that do not overlap."""


def compare_methods(
    long: pd.DataFrame,
    traces: Mapping[tuple[str, str], pd.DataFrame],
    a: str,
    b: str,
    split: str,
    metric: str,
    lower_is_better: bool,
) -> dict:
    """One claim "``a`` is better than ``b`` on ``metric``", read from the two methods' traces on the same
    scenarios of ``split`` (``traces[method, split]``): "holds" by the paired difference's value,
    "clearly" by its 95 % interval (:func:`claim_verdict`). ``long`` gives each side's own value."""
    value = long.set_index(["method", "split", "metric"])
    ra, rb = value.loc[(a, split, metric)], value.loc[(b, split, metric)]
    paired = paired_differences(traces[a, split], traces[b, split], metrics=(metric,))
    low, high = paired[f"d{metric}_ci"]
    holds, clearly = claim_verdict((paired[f"d{metric}"], low, high), lower_is_better)
    return {
        "split": split,
        "claim": f"{METHOD_LABELS.get(a, a)} {'lower' if lower_is_better else 'higher'} {metric} than "
        f"{METHOD_LABELS.get(b, b)}",
        "holds": holds,
        CLEARLY: clearly,
        "ours": f"{ra['value']:.2f} vs {rb['value']:.2f}",
        "difference [95% CI]": f"{paired[f'd{metric}']:+.2f} [{low:+.2f}, {high:+.2f}]",
    }


def claims_table(
    long: pd.DataFrame, traces: Mapping[tuple[str, str], pd.DataFrame], learned_baselines: tuple[str, ...]
) -> pd.DataFrame:
    """The paper's Table 1 claims, checked on our numbers (:func:`compare_methods`: "clearly" from the
    paired interval of the difference)."""
    rows = []
    for split in sorted(long["split"].unique()):
        for other in ("safediff_v", *learned_baselines):
            rows.append(compare_methods(long, traces, "safediff", other, split, "AHF", lower_is_better=True))
            rows.append(compare_methods(long, traces, "safediff", other, split, "SuR", lower_is_better=False))
    return pd.DataFrame(rows)


def q1_claims(long: pd.DataFrame, traces: Mapping[tuple[str, str], pd.DataFrame]) -> pd.DataFrame:
    """The paper's Q1 claims (Sec. 5): V+T against V on AHF and SuR, and against the geometric planner
    with a 3 cm hinge error on AHF; the same wording as :func:`claims_table`, so that a report that
    gathers both tables counts a claim once."""
    rows = []
    for split in sorted(long["split"].unique()):
        rows.append(compare_methods(long, traces, "safediff", "safediff_v", split, "AHF", lower_is_better=True))
        rows.append(compare_methods(long, traces, "safediff", "safediff_v", split, "SuR", lower_is_better=False))
        rows.append(compare_methods(long, traces, "safediff", "geometric", split, "AHF", lower_is_better=True))
    return pd.DataFrame(rows)


def across_machines(ours: pd.DataFrame, other: pd.DataFrame, metrics: tuple[str, ...] = ("SuR", "AHF")) -> pd.DataFrame:
    """Two runs of Table 1 (long tables, same commit, profile and seed) side by side, one row per
    (split, method): each metric on both machines, their difference and whether the two values are
    bit for bit the same. What a CPU of another kind changes, where the code and seed do not."""
    key = ["split", "method", "metric"]
    both = ours.merge(other, on=key, suffixes=("_ours", "_other"))
    rows = []
    for (split, method), group in both.groupby(["split", "method"], sort=False):
        row = {"split": split, "method": method}
        for _, r in group[group["metric"].isin(metrics)].iterrows():
            row[f"{r['metric']} ours"] = r["value_ours"]
            row[f"{r['metric']} other"] = r["value_other"]
            row[f"{r['metric']} diff"] = r["value_other"] - r["value_ours"]
        same = group["value_ours"].eq(group["value_other"]) | (group["value_ours"].isna() & group["value_other"].isna())
        row["every metric identical"] = bool(same.all())
        rows.append(row)
    return pd.DataFrame(rows)

"""The paper's Q2 (notebook 05): every method under a periodic push, calm rows beside it.

What success means under pushes (:func:`success_rule_table`: both readings of the rule), how fast the
force comes back after each push (:func:`recovery_times`, :func:`recovery_summary`) and the generated
reading of the claim (:func:`q2_reading`), all from the evaluation traces (``evaluation.evaluate``) of
the calm and the disturbed runs. The default push is the 25 N lean on the arm
(``sim.disturbance.DEFAULT_KIND``); everything here works for any kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from safediff_core.sim.disturbance import DisturbanceConfig
from safediff_core.studies.calibration import ANSWER_AHF_N, ANSWER_SUR_POINTS
from safediff_core.studies.table1 import benchmark_table
from safediff_core.task.methods import METHOD_LABELS, learned_methods
from safediff_core.task.metrics import MetricsConfig, summarize_episodes

RECOVERY_MARGIN_N = 2.0
"""Recovered: the harmful force back within this of the episode's own pre-push level (the median
before the first push). A margin over each episode's own level, not a fixed threshold, so that a
method whose calm force sits at 4 N is not counted as never recovering from a push it absorbed, nor one
at 0.5 N as recovered while it is still 4 N above its own level. 2 N is about the spread of the oracle's
calm force within an episode; a force *below* the pre-push level counts as recovered."""

POSED_SUR_POINTS, POSED_AHF_N = 15.0, 3.0
"""The push poses the question when the force-aware reference (admittance) beats the force-blind oracle
by this many SuR points (reading b) or this much AHF."""

_EDGE_S = 1e-6
"""A sample this close to a push's edge counts as after it (the trace's clock accumulates 500 Hz steps)."""


def _exempt_column(trace: pd.DataFrame) -> str:
    return "peak_exempt" if "peak_exempt" in trace.columns else "disturbed"


def success_rule_table(disturbed: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per method (rows labelled): success under both readings of the rule ((a) every state counts
    toward the 20 N peak; (b) the states of each push's first policy tick exempt) and the peak force
    in the exempt states and in all others: how much of a method's failure under (a) the first ticks
    alone explain."""
    rows = {}
    for method, trace in disturbed.items():
        exempt = trace[_exempt_column(trace)].to_numpy(dtype=bool)
        rows[METHOD_LABELS[method]] = {
            "SuR (a), every state (%)": 100.0
            * summarize_episodes(trace, MetricsConfig(impulse_exempt=False))["success"].mean(),
            "SuR (b), first tick exempt (%)": 100.0 * summarize_episodes(trace)["success"].mean(),
            "mean peak, exempt states (N)": trace[exempt].groupby("episode")["harmful_force"].max().mean(),
            "mean peak, other states (N)": trace[~exempt].groupby("episode")["harmful_force"].max().mean(),
            "states exempt (%)": 100.0 * exempt.mean(),
        }
    return pd.DataFrame(rows).T


STRICT_SUR = "SuR (a)"
"""The long table's name for success under reading (a) (every state counts toward the peak); ``SuR``
is reading (b), as everywhere else."""


def _cell(metric: str, value: float, low: float, high: float) -> str:
    if not np.isfinite(value):
        return "n/a"
    digits = 0 if metric.startswith(("SuR", "SaR")) else 2
    return f"{value:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def calm_and_pushed_table(
    traces: dict[tuple[str, str], pd.DataFrame], resamples: int = 1000, seed: int = 0
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(long, wide) tables of the calm and disturbed runs (keys ``(method, "calm" | "disturbed")``):
    the long one is :func:`~safediff_core.studies.table1.benchmark_table`'s (``split`` = the condition)
    plus a :data:`STRICT_SUR` row per run; the wide one reads ``value [low, high]``, a row per
    (condition, method) with both readings of SuR, AHF, MHF and SaR95@5."""
    metrics = ("SuR", "AHF", "MHF", "SaR95@5")
    long = benchmark_table(traces, resamples, seed, metrics=metrics)
    strict = benchmark_table(traces, resamples, seed, metrics=("SuR",), config=MetricsConfig(impulse_exempt=False))
    long = pd.concat([long, strict.assign(metric=STRICT_SUR)], ignore_index=True)
    cells = long.assign(cell=[_cell(*row) for row in long[["metric", "value", "low", "high"]].itertuples(index=False)])
    wide = cells.pivot_table(index=["split", "method"], columns="metric", values="cell", aggfunc="first")
    wide = wide[[STRICT_SUR, "SuR", *metrics[1:]]].rename(columns={"SuR": "SuR (b)"}).reset_index()
    wide = wide.rename(columns={"split": "condition"})
    wide["method"] = wide["method"].map(METHOD_LABELS)
    return long, wide.sort_values(["condition", "method"]).reset_index(drop=True)


def push_windows(disturbance: DisturbanceConfig, until_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(onsets, ends) in s of every push up to ``until_s``."""
    onsets = disturbance.onsets(until_s)
    return onsets, onsets + disturbance.duration_s


def recovery_times(
    trace: pd.DataFrame, disturbance: DisturbanceConfig, margin_n: float = RECOVERY_MARGIN_N
) -> pd.DataFrame:
    """Per episode and push: seconds from the push's **end** until the harmful force is back within
    ``margin_n`` of the episode's pre-push level (the median of the states before the first push).

    Counted from the end, so that a long push is not charged for its own duration; 0 if the force is
    already back at the first state after the push. ``recovery_s`` is NaN when it is not back before the
    next push begins (or the episode ends): never recovered in time. Pushes that end after the episode
    did are skipped. Columns: ``episode``, ``push``, ``end_s``, ``level_n``, ``recovery_s``.
    """
    rows = []
    for episode, steps in trace.groupby("episode", sort=True):
        t, harmful = steps["t"].to_numpy(), steps["harmful_force"].to_numpy()
        onsets, ends = push_windows(disturbance, float(t.max()))
        before = t < onsets[0] - _EDGE_S if len(onsets) else np.ones_like(t, dtype=bool)
        level = float(np.median(harmful[before])) if before.any() else np.nan
        for push, (end, next_onset) in enumerate(zip(ends, [*onsets[1:], np.inf], strict=True)):
            window = (t > end - _EDGE_S) & (t < next_onset - _EDGE_S)
            if not window.any():
                continue
            back = np.where(harmful[window] <= level + margin_n)[0]
            recovery = float(t[window][back[0]] - end) if back.size else np.nan
            rows.append(
                {"episode": episode, "push": push, "end_s": float(end), "level_n": level, "recovery_s": recovery}
            )
    return pd.DataFrame(rows, columns=["episode", "push", "end_s", "level_n", "recovery_s"])


def recovery_summary(recovery: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per method (rows labelled): pushes, median pre-push level, median and mean recovery of those
    recovered from, and the share never recovered from before the next push (which the median alone
    would hide)."""
    return pd.DataFrame(
        {
            METHOD_LABELS[m]: {
                "pushes": len(r),
                "median pre-push level (N)": r.groupby("episode")["level_n"].first().median(),
                "median recovery (s)": r["recovery_s"].median(),
                "mean recovery (s)": r["recovery_s"].mean(),
                "never recovered (%)": 100.0 * r["recovery_s"].isna().mean() if len(r) else np.nan,
            }
            for m, r in recovery.items()
        }
    ).T


@dataclass(frozen=True)
class Q2Reading:
    """The numbers the claim is read from, and the verdicts."""

    disturbed_ahf: dict[str, float]
    disturbed_sur: dict[str, float]
    """SuR under reading (b), per method."""
    calm_ahf: dict[str, float]
    never_recovered: dict[str, float]
    """Share (%) of pushes never recovered from before the next, per method."""
    learned_rank: tuple[str, ...]
    """Learned methods by disturbed AHF, lowest first."""
    posed: bool
    """The push poses the question: admittance beats the oracle by :data:`POSED_SUR_POINTS` SuR points
    or :data:`POSED_AHF_N` AHF."""
    answered: bool
    """V+T is ahead of V by :data:`ANSWER_SUR_POINTS` SuR points or :data:`ANSWER_AHF_N` AHF (that the
    lead is its force's, only V+T with its force replaced can say: the three-seed table's rows)."""
    holds: bool
    """The paper's comparative claim: V+T has the lowest disturbed AHF among the learned methods and
    opens the door at least as often as any of them."""
    disturbed_sur_a: dict[str, float] | None = None
    """SuR under reading (a) (every state counts), per method, where the table holds it: the question is
    posed under (b); whether the admittance planner's lead clears the bar under (a) too is said beside it."""

    def markdown(self) -> str:
        """The reading as a paragraph, every number from the fields above."""
        ahf, sur, rank, never = self.disturbed_ahf, self.disturbed_sur, self.learned_rank, self.never_recovered
        lines = [
            f"Under the pushes the force-aware admittance planner has SuR {sur['admittance']:.0f}% and AHF "
            f"{ahf['admittance']:.2f} N, the force-blind oracle {sur['oracle']:.0f}% and {ahf['oracle']:.2f} N: "
            + (
                "**the push poses the question** (force is needed to keep the force low)."
                if self.posed
                else "**the push does not pose the question** (a force-blind planner does as well)."
            ),
            f"SafeDiff (V+T) has SuR **{sur['safediff']:.0f}%** and AHF **{ahf['safediff']:.2f} N** "
            f"(calm: {self.calm_ahf['safediff']:.2f} N), V {sur['safediff_v']:.0f}% and {ahf['safediff_v']:.2f} N: "
            + (
                "**V+T is ahead of V by the bar** (whether by its force, V+T with its force replaced says)."
                if self.answered
                else f"**V+T does not answer it** (the bar: {ANSWER_SUR_POINTS:.0f} SuR points or "
                f"{ANSWER_AHF_N:.0f} N AHF ahead of V)."
            ),
            self._strict_sentence(),
            f"V+T ranks {rank.index('safediff') + 1} of {len(rank)} learned methods by disturbed AHF "
            f"(best: {METHOD_LABELS[rank[0]]}, {ahf[rank[0]]:.2f} N); pushes never recovered from before the "
            f"next: V+T {never['safediff']:.0f}%, V {never['safediff_v']:.0f}%, admittance {never['admittance']:.0f}%.",
            "**The paper's Q2 claim holds among the learned methods at this profile.**"
            if self.holds
            else "**The paper's Q2 claim (V+T lowest harmful force and still opening the door) does not hold at "
            "this profile**; the rows above are the evidence.",
        ]
        return " ".join(line for line in lines if line)

    def _strict_sentence(self) -> str:
        if self.disturbed_sur_a is None:
            return ""
        lead = self.disturbed_sur_a["admittance"] - self.disturbed_sur_a["oracle"]
        verdict = "clearing" if lead >= POSED_SUR_POINTS else "below"
        return (
            f"Under reading (a), every state counted, the admittance planner leads the oracle by {lead:.0f} SuR "
            f"points, {verdict} the {POSED_SUR_POINTS:.0f}-point bar."
        )


def q2_reading(long: pd.DataFrame, recovery: dict[str, pd.DataFrame]) -> Q2Reading:
    """Read Q2 from the long table of the calm and disturbed runs (``benchmark_table`` with
    ``split`` = ``"calm"`` / ``"disturbed"``, SuR under reading (b)) and the recovery times of the
    disturbed runs."""
    value = long.set_index(["method", "split", "metric"])["value"]
    methods = list(recovery)
    disturbed_ahf = {m: float(value[m, "disturbed", "AHF"]) for m in methods}
    disturbed_sur = {m: float(value[m, "disturbed", "SuR"]) for m in methods}
    rank = tuple(sorted((m for m in learned_methods() if m in methods), key=lambda m: disturbed_ahf[m]))
    holds = rank[0] == "safediff" and disturbed_sur["safediff"] >= max(disturbed_sur[m] for m in rank)

    def leads(a: str, b: str, sur_points: float, ahf_n: float) -> bool:
        return disturbed_sur[a] - disturbed_sur[b] >= sur_points or disturbed_ahf[b] - disturbed_ahf[a] >= ahf_n

    return Q2Reading(
        disturbed_ahf=disturbed_ahf,
        disturbed_sur=disturbed_sur,
        calm_ahf={m: float(value[m, "calm", "AHF"]) for m in methods},
        never_recovered={m: 100.0 * float(r["recovery_s"].isna().mean()) for m, r in recovery.items()},
        learned_rank=rank,
        posed=leads("admittance", "oracle", POSED_SUR_POINTS, POSED_AHF_N),
        answered=leads("safediff", "safediff_v", ANSWER_SUR_POINTS, ANSWER_AHF_N),
        holds=holds,
        disturbed_sur_a=(
            {m: float(value[m, "disturbed", STRICT_SUR]) for m in methods}
            if (methods[0], "disturbed", STRICT_SUR) in value.index
            else None
        ),
    )

"""The paper's Q2 (notebook 05): every method under impulsive disturbances of its commanded target.

What success means under impulses (:func:`success_rule_table`), how fast the force comes back after
each impulse (:func:`recovery_times`, :func:`recovery_summary`) and the generated reading of the
claim (:func:`q2_reading`), all from the evaluation traces (``evaluation.evaluate``) of the calm and
the disturbed runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from safediff_core.task.methods import LEARNED_METHODS, METHOD_LABELS
from safediff_core.task.metrics import MetricsConfig, summarize_episodes

RECOVERY_THRESHOLD_N = 5.0
"""Recovered: the harmful force back under this after an impulse (the paper's lowest SaR threshold)."""


def success_rule_table(disturbed: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per method (rows labelled), the disturbed runs' success with the impulses exempt from the
    force limit (our rule) and strict, next to the peak force during and between the impulses: how
    much of a method's failure under the strict rule the impulses alone explain."""
    rows = {}
    for method, trace in disturbed.items():
        pushed = trace["disturbed"].to_numpy(dtype=bool)
        rows[METHOD_LABELS[method]] = {
            "SuR, impulses exempt (%)": 100.0 * summarize_episodes(trace)["success"].mean(),
            "SuR, strict (%)": 100.0 * summarize_episodes(trace, MetricsConfig(impulse_exempt=False))["success"].mean(),
            "mean peak during impulses (N)": trace[pushed].groupby("episode")["harmful_force"].max().mean(),
            "mean peak between impulses (N)": trace[~pushed].groupby("episode")["harmful_force"].max().mean(),
            "states during impulses (%)": 100.0 * pushed.mean(),
        }
    return pd.DataFrame(rows).T


def recovery_times(trace: pd.DataFrame, onsets: np.ndarray, threshold_n: float = RECOVERY_THRESHOLD_N) -> pd.DataFrame:
    """Per episode and impulse: seconds from the impulse's onset until the harmful force is back
    under ``threshold_n`` after having exceeded it (0 if it never exceeded it).

    ``recovery_s`` is NaN when the force is still above the threshold at the next impulse or at the
    end of the episode (never recovered in time); impulses after the episode ended are skipped.
    """
    rows = []
    ends = [*onsets[1:], np.inf]
    for episode, steps in trace.groupby("episode", sort=True):
        t, harmful = steps["t"].to_numpy(), steps["harmful_force"].to_numpy()
        for onset, end in zip(onsets, ends, strict=True):
            window = (t > onset) & (t <= end)
            if not window.any():
                continue
            above = harmful[window] > threshold_n
            if not above.any():
                recovery = 0.0
            else:
                below_after = np.where(~above & (np.arange(above.size) > np.argmax(above)))[0]
                recovery = float(t[window][below_after[0]] - onset) if below_after.size else np.nan
            rows.append({"episode": episode, "onset_s": float(onset), "recovery_s": recovery})
    return pd.DataFrame(rows, columns=["episode", "onset_s", "recovery_s"])


def recovery_summary(recovery: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per method (rows labelled): impulses, median and mean recovery of those recovered from, and
    the share never recovered from within their period (which the median alone would hide)."""
    return pd.DataFrame(
        {
            METHOD_LABELS[m]: {
                "impulses": len(r),
                "median recovery (s)": r["recovery_s"].median(),
                "mean recovery (s)": r["recovery_s"].mean(),
                "never recovered (%)": 100.0 * r["recovery_s"].isna().mean() if len(r) else np.nan,
            }
            for m, r in recovery.items()
        }
    ).T


@dataclass(frozen=True)
class Q2Reading:
    """The numbers the claim is read from, and the verdict."""

    disturbed_ahf: dict[str, float]
    disturbed_sur: dict[str, float]
    calm_ahf: dict[str, float]
    never_recovered: dict[str, float]
    """Share (%) of impulses never recovered from, per method."""
    learned_rank: tuple[str, ...]
    """Learned methods by disturbed AHF, lowest first."""
    holds: bool
    """The paper's Q2: V+T has the lowest disturbed AHF among the learned methods and opens the door
    at least as often as any of them."""

    def markdown(self) -> str:
        """The reading as a paragraph, every number from the fields above."""
        ahf, sur, rank, never = self.disturbed_ahf, self.disturbed_sur, self.learned_rank, self.never_recovered
        lines = [
            f"Under the impulses, SafeDiff (V+T) has AHF **{ahf['safediff']:.2f} N** "
            f"(calm: {self.calm_ahf['safediff']:.2f} N) and SuR **{sur['safediff']:.0f}%**; "
            f"it ranks **{rank.index('safediff') + 1} of {len(rank)}** learned methods by disturbed AHF "
            f"(best: {METHOD_LABELS[rank[0]]}, {ahf[rank[0]]:.2f} N).",
            f"The admittance planner, which reacts to the measured force by construction, has "
            f"{ahf['admittance']:.2f} N and SuR {sur['admittance']:.0f}%; "
            f"the oracle (true arc, no force feedback) {ahf['oracle']:.2f} N.",
            f"Impulses never recovered from within their period: V+T {never['safediff']:.0f}%, "
            f"V {never['safediff_v']:.0f}%, admittance {never['admittance']:.0f}%.",
            "**The paper's Q2 claim holds among the learned methods at this profile.**"
            if self.holds
            else "**The paper's Q2 claim (V+T lowest harmful force and still opening the door) does not hold at "
            "this profile**; the rows above are the evidence.",
        ]
        return " ".join(lines)


def q2_reading(long: pd.DataFrame, recovery: dict[str, pd.DataFrame]) -> Q2Reading:
    """Read Q2 from the long table of the calm and disturbed runs (``benchmark_table`` with
    ``split`` = ``"calm"`` / ``"disturbed"``) and the recovery times of the disturbed runs."""
    value = long.set_index(["method", "split", "metric"])["value"]
    methods = list(recovery)
    disturbed_ahf = {m: float(value[m, "disturbed", "AHF"]) for m in methods}
    disturbed_sur = {m: float(value[m, "disturbed", "SuR"]) for m in methods}
    rank = tuple(sorted(LEARNED_METHODS, key=lambda m: disturbed_ahf[m]))
    holds = rank[0] == "safediff" and disturbed_sur["safediff"] >= max(disturbed_sur[m] for m in LEARNED_METHODS)
    return Q2Reading(
        disturbed_ahf=disturbed_ahf,
        disturbed_sur=disturbed_sur,
        calm_ahf={m: float(value[m, "calm", "AHF"]) for m in methods},
        never_recovered={m: 100.0 * float(r["recovery_s"].isna().mean()) for m, r in recovery.items()},
        learned_rank=rank,
        holds=holds,
    )

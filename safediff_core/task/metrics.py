"""The paper's force-safety metrics (Sec. 5.1), as pure functions over per-episode traces.

A trace has one row per **executed planned state** (the paper evaluates "with the states planned
along the way"), with at least ``episode``, ``door_angle_deg`` and ``harmful_force``.

Definitions, with our reading of the vague parts (``docs/design.md``, "Reading the paper"):

* **success**: the door passes ``success_angle_deg`` (30 degrees in simulation) and the episode's
  peak **harmful** force stays under ``max_force_n`` (20 N). We read the paper's "peak force" as the
  harmful force because the effective force must grow with hinge friction, which is no safety
  issue. A physics failure is never a success. Under a disturbance (``sim.disturbance``; notebook 05)
  two readings exist, and the tables show both: (a) every state counts toward the peak, as in calm
  episodes (``impulse_exempt=False``); (b) the paper's reading, which its disturbed real-robot rows
  imply (SuR 100% with a mean peak force of 28-32 N, above its 20 N limit): the states in the trace
  column ``peak_exempt`` are left out of the peak-force part. For the setpoint jump those are the
  states sampled while the target is displaced (its ~90 N is set by the jump and the controller's
  stiffness before any planner could react); for a push in the physics, the state at the end of the
  policy tick in which the push began to act (an onset on a tick's end belongs to the next tick), before
  a 10 Hz planner could answer it. Every other metric
  counts those states. Traces written before ``peak_exempt`` existed use ``disturbed``.
* **SuR**: successful episodes / all episodes, in %.
* **AHF** / **MHF**: mean over episodes of each episode's mean / maximum harmful force, in N, over
  *all* episodes (failures included: a failed opening still strained the door).
* **SaR-p@f**: an episode is *safe* if at least p% of its planned states have harmful force <= f;
  SaR = safe successful episodes / successful episodes, in %, so at most 100. With no successful
  episode SaR is undefined and reported as NaN (``null`` in JSON).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

REQUIRED_COLUMNS = ("episode", "door_angle_deg", "harmful_force")


@dataclass(frozen=True)
class MetricsConfig:
    """Thresholds of the metrics; defaults are the paper's simulation settings."""

    success_angle_deg: float = 30.0
    """The door must open past this angle."""
    max_force_n: float = 20.0
    """Peak harmful force allowed in a successful episode."""
    impulse_exempt: bool = True
    """Reading (b): leave the trace's ``peak_exempt`` states out of the peak-force criterion (see the
    module docstring); ``False`` is reading (a), every state counted."""
    thresholds_n: tuple[float, ...] = (5.0, 10.0, 15.0)
    """Force thresholds f of SaR-95@f and SaR-80@f."""
    safe_fractions: tuple[int, ...] = (95, 80)
    """Percentages p of SaR-p."""


def _check_trace(trace: pd.DataFrame) -> None:
    missing = [c for c in REQUIRED_COLUMNS if c not in trace.columns]
    if missing:
        raise ValueError(f"trace lacks column(s) {missing}; it needs {list(REQUIRED_COLUMNS)}")
    bad = trace.loc[~np.isfinite(trace["harmful_force"].to_numpy(dtype=float)), "episode"]
    if len(bad):
        raise ValueError(f"non-finite harmful force in episode(s) {sorted(set(bad.tolist()))[:10]}")
    if (trace["harmful_force"] < 0).any():
        raise ValueError("harmful force is a magnitude and cannot be negative")


def safe_fraction(harmful: np.ndarray, threshold_n: float) -> float:
    """Fraction of planned states whose harmful force is at most ``threshold_n``."""
    harmful = np.asarray(harmful, dtype=float)
    if harmful.size == 0:
        raise ValueError("an episode needs at least one executed planned state")
    return float(np.mean(harmful <= threshold_n))


def success_rule(opened_deg: float, peak_harmful_n: float, failed: bool, config: MetricsConfig) -> bool:
    """The paper's success rule, the one place it is written: the door opened past the angle, the peak
    harmful force stayed under the limit, and physics did not fail."""
    return bool(opened_deg > config.success_angle_deg and peak_harmful_n < config.max_force_n and not failed)


def episode_success(trace: pd.DataFrame, config: MetricsConfig, failure: str | None = None) -> bool:
    """Success of one episode's trace: door past the angle, peak harmful force under the limit
    (outside the ``peak_exempt`` states, or ``disturbed`` in older traces, when ``config.impulse_exempt``)."""
    if len(trace) == 0 or failure:
        return False
    harmful = trace["harmful_force"]
    exempt = "peak_exempt" if "peak_exempt" in trace.columns else "disturbed"
    if config.impulse_exempt and exempt in trace.columns:
        harmful = harmful[~trace[exempt].to_numpy(dtype=bool)]
    peak = float(harmful.max()) if len(harmful) else 0.0
    return success_rule(float(trace["door_angle_deg"].max()), peak, False, config)


def summarize_episodes(traces: pd.DataFrame, config: MetricsConfig | None = None) -> pd.DataFrame:
    """One row per episode: mean/max harmful force, max angle, success and the safe fractions.

    A ``failure`` column (non-empty string = physics failure), when present, makes that episode a
    failure whatever its forces.
    """
    config = config or MetricsConfig()
    _check_trace(traces)
    rows = []
    for episode, trace in traces.groupby("episode", sort=True):
        failure = None
        if "failure" in trace.columns:
            flags = [f for f in trace["failure"].tolist() if isinstance(f, str) and f]
            failure = flags[0] if flags else None
        harmful = trace["harmful_force"].to_numpy(dtype=float)
        row = {
            "episode": episode,
            "steps": len(trace),
            "mean_harmful": float(harmful.mean()),
            "max_harmful": float(harmful.max()),
            "max_angle_deg": float(trace["door_angle_deg"].max()),
            "success": episode_success(trace, config, failure),
        }
        for f in config.thresholds_n:
            row[f"safe_fraction@{f:g}"] = safe_fraction(harmful, f)
        rows.append(row)
    return pd.DataFrame(rows)


def compute_metrics(traces: pd.DataFrame, config: MetricsConfig | None = None) -> dict[str, float | int]:
    """SuR, AHF, MHF and SaR-p@f for every configured p and f, from per-step traces.

    Raises ``ValueError`` on an empty set: a metric over no episodes would be a made-up number.
    """
    config = config or MetricsConfig()
    if len(traces) == 0:
        raise ValueError("no episodes to compute metrics over (empty trace set)")
    episodes = summarize_episodes(traces, config)
    return metrics_from_episodes(episodes, config)


def metrics_from_episodes(episodes: pd.DataFrame, config: MetricsConfig | None = None) -> dict[str, float | int]:
    """The aggregate metrics from :func:`summarize_episodes` rows."""
    n = len(episodes)
    if n == 0:
        raise ValueError("no episodes to compute metrics over (empty episode set)")
    point = metrics_over_draws(episodes, np.arange(n)[None, :], config)
    return {"episodes": n, **{key: float(values[0]) for key, values in point.items()}}


def metrics_over_draws(
    episodes: pd.DataFrame, draws: np.ndarray, config: MetricsConfig | None = None
) -> dict[str, np.ndarray]:
    """SuR, AHF, MHF and every SaR of each row of ``draws`` (positions into ``episodes``, one resampled
    episode set per row), as arrays of one value per row: the one definition of the aggregates, for
    the point estimate (one row of every episode) and for a bootstrap's thousand resamples at once."""
    config = config or MetricsConfig()
    success = episodes["success"].to_numpy(dtype=bool)[draws]
    n_success = success.sum(axis=1)
    out = {
        "SuR": 100.0 * success.mean(axis=1),
        "AHF": episodes["mean_harmful"].to_numpy(dtype=float)[draws].mean(axis=1),
        "MHF": episodes["max_harmful"].to_numpy(dtype=float)[draws].mean(axis=1),
    }
    for p in config.safe_fractions:
        for f in config.thresholds_n:
            safe = (episodes[f"safe_fraction@{f:g}"].to_numpy() >= p / 100.0)[draws]
            safe_successes = (safe & success).sum(axis=1)
            out[f"SaR{p}@{f:g}"] = np.where(n_success > 0, 100.0 * safe_successes / np.maximum(n_success, 1), np.nan)
    return out


def selection_cost(traces: pd.DataFrame, config: MetricsConfig | None = None) -> float:
    """The checkpoint-selection cost of a set of validation rollouts (lower is better):

        cost = AHF + max_force_n * (fraction of episodes whose door stayed at or below the success angle),

    the mean harmful force, with a door that did not open charged the success rule's force limit. One
    continuous scale for force and success, so that one lucky success in a handful of rollouts cannot
    outweigh a halved force, and a planner that barely moves the door (little force) is not preferred."""
    config = config or MetricsConfig()
    episodes = summarize_episodes(traces, config)
    unopened = float((episodes["max_angle_deg"] <= config.success_angle_deg).mean())
    return metrics_from_episodes(episodes, config)["AHF"] + config.max_force_n * unopened

"""Reference answers of the graded exercises (:mod:`safediff_core.exercises`). Try first."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def harmful_force(forces: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """|F - (F . t) t| per row: what is left of the force once its component along the arc is removed."""
    forces, tangents = np.asarray(forces, dtype=float), np.asarray(tangents, dtype=float)
    effective = np.sum(forces * tangents, axis=1, keepdims=True)
    return np.linalg.norm(forces - effective * tangents, axis=1)


def perturbation_offset(t: float, amplitudes, decays, directions, starts, tangent: np.ndarray) -> np.ndarray:
    """Sum over the cycles that have started of ``a exp(-k (t - t0))`` along ``cos(phi) r + sin(phi) z``,
    with ``r = z x tangent`` the horizontal direction across the arc: always orthogonal to the tangent."""
    z = np.array([0.0, 0.0, 1.0])
    radial = np.cross(z, tangent)
    offset = np.zeros(3)
    for a, k, phi, t0 in zip(amplitudes, decays, directions, starts, strict=True):
        if t >= t0:
            offset += a * np.exp(-k * (t - t0)) * (np.cos(phi) * radial + np.sin(phi) * z)
    return offset


def attention_weights(queries: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """``softmax_k(q_l . k_k / sqrt(d))`` for every planned step l: each row sums to one."""
    scores = np.asarray(queries, dtype=float) @ np.asarray(keys, dtype=float).T / np.sqrt(np.shape(keys)[1])
    scores -= scores.max(axis=1, keepdims=True)  # the same softmax, without overflow
    weights = np.exp(scores)
    return weights / weights.sum(axis=1, keepdims=True)


def ddim_step(x_t, x0_pred, alpha_bar_t: float, alpha_bar_prev: float):
    """The deterministic DDIM update: the noise implied by ``x_t`` and the predicted clean plan, then
    the clean plan re-noised to the previous step's level with that same noise."""
    epsilon = (x_t - alpha_bar_t**0.5 * x0_pred) / (1.0 - alpha_bar_t) ** 0.5
    return alpha_bar_prev**0.5 * x0_pred + (1.0 - alpha_bar_prev) ** 0.5 * epsilon


def bootstrap_interval(values: np.ndarray, resamples: int, rng: np.random.Generator) -> tuple[float, float]:
    """Resample the scenarios with replacement, take each resample's mean, read the 2.5th and 97.5th
    percentiles of those means."""
    values = np.asarray(values, dtype=float)
    means = values[rng.integers(0, len(values), (resamples, len(values)))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return float(low), float(high)


def recovery_time(
    t: np.ndarray, harmful: np.ndarray, first_onset: float, end: float, next_onset: float, margin: float
) -> float:
    """The level is the median force before the first push; among the states from the push's end up
    to the next push, the first within ``margin`` of it (at most ``level + margin``), minus ``end``;
    NaN if there is none."""
    level = np.median(harmful[t < first_onset - 1e-6])
    window = (t > end - 1e-6) & (t < next_onset - 1e-6)
    back = np.where(harmful[window] <= level + margin)[0]
    return float(t[window][back[0]] - end) if back.size else float("nan")


def dagger_aggregate(dataset: list, visited: list, expert: Callable) -> list:
    """D <- D + {(o, expert(o)) : o visited by the policy}: the states come from the learner, the labels
    from the expert (Ross et al. 2011)."""
    return [*dataset, *((obs, expert(obs)) for obs in visited)]


def measured_forces(
    true: np.ndarray, t: np.ndarray, bias: np.ndarray, drift: np.ndarray, latency_ticks: int
) -> np.ndarray:
    """What the planner sees: the reading of ``latency_ticks`` ticks ago (the first one until then),
    plus the episode's constant bias and a drift that grows linearly with time."""
    true = np.asarray(true, dtype=float)
    late = true[np.maximum(np.arange(len(true)) - latency_ticks, 0)]
    return late + np.asarray(bias) + np.asarray(drift) * np.asarray(t)[:, None]


def claim_verdict(ours: tuple, theirs: tuple, lower_is_better: bool) -> tuple[bool, bool]:
    """A claim "ours is better" holds when our point estimate is better; it holds *clearly* when, in
    addition, the two 95% intervals do not overlap."""
    (value, low, high), (other, other_low, other_high) = ours, theirs
    holds = value < other if lower_is_better else value > other
    apart = high < other_low if lower_is_better else low > other_high
    return bool(holds), bool(holds and apart)

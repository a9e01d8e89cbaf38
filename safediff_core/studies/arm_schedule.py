"""The arc followers' lead schedule on a stiffer arm, fitted on the oracle on ``val`` only.

The lead schedule (``policies.planners.ArcFollowerConfig``) was tuned on the paper's arm (3 kN/m).
On a stiffer arm the same lead pulls harder (the arm and the grasp in series, ``sim.stiffness``), so
the calibration study's ``arm_stiffness`` axis rescales it by powers of the series-stiffness ratio
``r = K_s(3 kN/m) / K_s(K_a)``: the lead by ``r**a``, the speed regulator's gain by ``r**b``
(:func:`~safediff_core.policies.planners.schedule_for_arm_stiffness`). :func:`schedule_grid` scores the
oracle at every (a, b) of a grid and every arm on ``val`` scenarios, each row saved as it finishes
(resumable); :func:`best_exponents` picks the pair the criterion written before the fit names: every
door open (SuR >= 99 %) on every arm, then the mean episode length closest to the paper's arm's (the
demonstrations keep their pace), summed over the arms. Test scenarios are only for the pair chosen.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from safediff_core.policies import OraclePlanner, run_episode
from safediff_core.policies.planners import GAIN_EXPONENT, LEAD_EXPONENT, ArcFollowerConfig, schedule_for_arm_stiffness
from safediff_core.sim.env import DoorOpeningEnv
from safediff_core.sim.stiffness import PAPER_ARM_STIFFNESS
from safediff_core.studies.table1 import interval_cell, interval_scores
from safediff_core.task.regime import Regime
from safediff_core.task.scenarios import scenario_set
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import machine_description
from safediff_core.utils.results_log import ResultsLog

MIN_SUR = 99.0
"""The fit's first criterion: the oracle opens at least this share of the doors (%) on every arm."""


def score_schedule(arm: float, lead_exponent: float, gain_exponent: float, split: str, episodes: int) -> dict:
    """The oracle on an arm of mean stiffness ``arm`` with the schedule of exponents (a, b) on
    ``episodes`` scenarios of ``split`` (base seed 0): SuR, AHF, MHF with intervals and the mean
    episode length in ticks."""
    schedule = schedule_for_arm_stiffness(ArcFollowerConfig(), arm, lead_exponent, gain_exponent)
    env = DoorOpeningEnv(Regime(arm_stiffness=arm).env_config(split, render=False))
    try:
        planner = OraclePlanner(schedule)
        traces = [
            run_episode(env, planner, seed=s.seed, door_id=s.door_id, episode=s.index).trace
            for s in scenario_set(split, episodes, 0)
        ]
    finally:
        env.close()
    trace = pd.concat(traces, ignore_index=True)
    ticks = float(trace.groupby("episode").size().mean())
    return interval_scores(trace, ("SuR", "AHF", "MHF")) | {"ticks": ticks}


def schedule_grid(
    arms: tuple[float, ...],
    exponents: tuple[tuple[float, float], ...],
    results: Path,
    split: str = "val",
    episodes: int = 40,
    progress: bool = True,
) -> list[dict]:
    """Every (arm, (a, b)) on ``split``, one row each, kept in ``results`` (resumable). On the paper's
    arm ``r = 1`` and every pair is today's schedule, so it is scored once, as (0, 0)."""
    log = ResultsLog(results, _key)
    cells = [(arm, pair) for arm in arms for pair in ([(0.0, 0.0)] if arm == PAPER_ARM_STIFFNESS else exponents)]
    cells = [(arm, (a, b)) for arm, (a, b) in cells if (arm, a, b, split, episodes) not in log]
    for arm, (a, b) in tqdm(cells, desc=f"lead schedule on {split}", disable=not progress):
        with log.entry((arm, a, b, split, episodes)) as row:
            start = time.perf_counter()
            row |= {"arm": arm, "lead_exponent": a, "gain_exponent": b, "split": split, "episodes": episodes}
            row |= score_schedule(arm, a, b, split, episodes) | {"seconds": round(time.perf_counter() - start, 1)}
    return log.rows


def _key(row: Mapping) -> tuple:
    return (row["arm"], row["lead_exponent"], row["gain_exponent"], row["split"], row["episodes"])


def best_exponents(rows: list[dict], split: str = "val") -> tuple[float, float]:
    """The (a, b) whose oracle opens >= :data:`MIN_SUR` % of the doors on every stiffer arm of ``split``'s
    rows, then whose mean episode lengths lie closest, summed over the arms, to the paper's arm's."""
    rows = [r for r in rows if r["split"] == split]
    reference = next(r["ticks"] for r in rows if r["arm"] == PAPER_ARM_STIFFNESS)
    by_pair: dict[tuple[float, float], list[dict]] = {}
    for r in rows:
        if r["arm"] != PAPER_ARM_STIFFNESS:
            by_pair.setdefault((r["lead_exponent"], r["gain_exponent"]), []).append(r)
    arms = {r["arm"] for group in by_pair.values() for r in group}
    eligible = {
        pair: sum(abs(r["ticks"] - reference) for r in group)
        for pair, group in by_pair.items()
        if {r["arm"] for r in group} == arms and all(r["SuR"] >= MIN_SUR for r in group)
    }
    if not eligible:
        raise ValueError(f"no pair of exponents opens {MIN_SUR:g} % of the doors on every arm of {split!r}")
    return min(eligible, key=eligible.get)


def schedule_markdown(rows: list[dict]) -> str:
    """Every row: split, arm, exponents, SuR, AHF, MHF with intervals, mean ticks, seconds."""
    lines = [
        "| split | arm (N/m) | lead exponent a | gain exponent b | SuR % | AHF (N) | MHF (N) | ticks | s | commit |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = " | ".join(interval_cell(r, m, digits) for m, digits in (("SuR", 1), ("AHF", 2), ("MHF", 2)))
        lines.append(
            f"| {r['split']} | {r['arm']:g} | {r['lead_exponent']:g} | {r['gain_exponent']:g} | {cells} | "
            f"{r['ticks']:.1f} | {r['seconds']:.0f} | `{r['commit'][:8]}` |"
        )
    return "\n".join(lines) + "\n"


def main(
    results: Path,
    *,
    arms: Sequence[float] = (3000.0, 5000.0, 8000.0),
    lead_exponents: Sequence[float] = (0.4, 0.5, 0.6),
    gain_exponents: Sequence[float] = (2.0, 3.0, 4.0),
    episodes: int = 40,
    test_episodes: int = 150,
) -> str:
    """``benchmarks/arm_stiffness_schedule.py``: the grid of (lead, gain) exponents on ``episodes`` ``val``
    scenarios per arm, the pair chosen there (:func:`best_exponents`) and today's schedule (a = b = 0) on
    ``test_episodes`` ``test_unseen`` scenarios, into the results log ``results``; the markdown beside it
    is rewritten and returned."""
    pairs = tuple((a, b) for a in lead_exponents for b in gain_exponents)
    rows = schedule_grid(tuple(arms), pairs, results, "val", episodes)
    chosen = best_exponents(rows)
    for pair in (chosen, (0.0, 0.0)):
        rows = schedule_grid(tuple(arms), (pair,), results, "test_unseen", test_episodes)
    in_code = (LEAD_EXPONENT, GAIN_EXPONENT)
    head = (
        f"The oracle on arms of mean stiffness {', '.join(f'{a:g}' for a in arms)} N/m (the paper's spread, "
        f"100 N/m), its lead scaled by r**a and its speed regulator's gain by r**b, r = K_s(3000)/K_s(arm); "
        f"95% scenario-bootstrap intervals, base seed 0; ticks: mean episode length (0.1 s each). The grid on "
        f"{episodes} `val` scenarios; chosen there (every door open on every arm, then the pace of the "
        f"paper's arm): a = {chosen[0]:g}, b = {chosen[1]:g}"
        + ("" if chosen == in_code else f" (the code's defaults: a = {in_code[0]:g}, b = {in_code[1]:g}; update them)")
        + f". On {test_episodes} `test_unseen` scenarios only the chosen pair and today's schedule (a = b = 0). "
        f"Machine: {machine_description()['processor']}; s: each row's seconds, "
        f"{sum(r['seconds'] for r in rows) / 60:.1f} min in all.\n\n"
    )
    text = head + schedule_markdown(rows)
    write_text_atomic(results.with_suffix(".md"), text)
    return text

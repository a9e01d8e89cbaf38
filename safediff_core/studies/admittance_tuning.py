"""The admittance planner's gains under a push, tuned on ``val`` only: how far a force-aware planner at
10 Hz gets without learning.

The planner's defaults were chosen calm (``benchmarks/results/design_decisions.md``). Under a sustained
lean the relief it accumulates is what answers the push, and what outlives it when the lean ends, so
its gain (how much of the measured harmful displacement one call relieves) and leak (how fast an old
relief decays) are the two knobs. :func:`gain_grid` scores every pair of a grid on ``val`` scenarios,
each row saved as it finishes (resumable); :func:`best_gains` picks the pair with the highest success
(reading (b)), then the lowest AHF. Test scenarios are only for the pair chosen.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from safediff_core.policies import AdmittanceConfig, AdmittancePlanner, run_episode
from safediff_core.sim.env import DoorOpeningEnv
from safediff_core.studies.table1 import interval_scores, readings_cells
from safediff_core.task.regime import Regime
from safediff_core.task.scenarios import scenario_set
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import machine_description
from safediff_core.utils.results_log import ResultsLog


def score_gains(
    gain: float, leak: float, split: str, episodes: int, kind: str = "tool_lean", size: float | None = None
) -> dict:
    """The admittance planner at (``gain``, ``leak``) on ``episodes`` scenarios of ``split`` (base seed 0)
    under the periodic push ``kind`` at ``size``: SuR under both readings, AHF and MHF with intervals."""
    admittance = dataclasses.replace(AdmittanceConfig(), gain=gain, leak=leak)
    env = DoorOpeningEnv(Regime(disturbance=kind, disturbance_size=size).env_config(split, render=False))
    try:
        planner = AdmittancePlanner(admittance=admittance)
        traces = [
            run_episode(env, planner, seed=s.seed, door_id=s.door_id, episode=s.index).trace
            for s in scenario_set(split, episodes, 0)
        ]
    finally:
        env.close()
    return interval_scores(pd.concat(traces, ignore_index=True), ("SuR", "AHF", "MHF"), strict_success=True)


def gain_grid(
    gains: tuple[float, ...],
    leaks: tuple[float, ...],
    results: Path,
    split: str = "val",
    episodes: int = 40,
    kind: str = "tool_lean",
    size: float | None = None,
    progress: bool = True,
) -> list[dict]:
    """Every (gain, leak) of the grid on ``split``, one row each, kept in ``results`` (resumable)."""
    log = ResultsLog(results, _key)
    grid = [(g, leak) for g in gains for leak in leaks if (g, leak, split, kind, size) not in log]
    for gain, leak in tqdm(grid, desc=f"admittance gains on {split}", disable=not progress):
        with log.entry((gain, leak, split, kind, size)) as row:
            row |= {"gain": gain, "leak": leak, "split": split, "kind": kind, "size": size, "episodes": episodes}
            row |= score_gains(gain, leak, split, episodes, kind, size)
    return log.rows


def _key(row: Mapping) -> tuple:
    return (row["gain"], row["leak"], row["split"], row["kind"], row["size"])


def best_gains(rows: list[dict], split: str = "val") -> tuple[float, float]:
    """The (gain, leak) with the highest SuR under reading (b) on ``split``, then the lowest AHF."""
    candidates = [r for r in rows if r["split"] == split]
    best = max(candidates, key=lambda r: (r["SuR"], -r["AHF"]))
    return best["gain"], best["leak"]


def gains_markdown(rows: list[dict]) -> str:
    """Every row: split, gain, leak, SuR (a) and (b), AHF, MHF with intervals."""

    lines = [
        "| split | gain | leak | SuR (a) % | SuR (b) % | AHF (N) | MHF (N) | commit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['split']} | {r['gain']:g} | {r['leak']:g} | {readings_cells(r)} | `{r['commit'][:8]}` |")
    return "\n".join(lines) + "\n"


def main(
    results: Path,
    *,
    gains: Sequence[float] = (0.5, 0.8, 1.0),
    leaks: Sequence[float] = (0.02, 0.1, 0.3),
    episodes: int = 40,
) -> str:
    """``benchmarks/admittance_tuning.py``: the (gain, leak) grid under the lean on ``episodes`` ``val``
    scenarios, then on as many ``test_unseen`` scenarios only the pair chosen on ``val`` (:func:`best_gains`)
    and the calm defaults, into the results log ``results``; the markdown beside it is rewritten and returned."""
    start = time.perf_counter()
    rows = gain_grid(tuple(gains), tuple(leaks), results, "val", episodes)
    gain, leak = best_gains(rows)
    defaults = AdmittanceConfig()
    for pair in {(gain, leak), (defaults.gain, defaults.leak)}:
        rows = gain_grid((pair[0],), (pair[1],), results, "test_unseen", episodes)
    head = (
        f"The admittance planner under the periodic 25 N lean on the arm, {episodes} scenarios per row "
        f"(base seed 0), 95% scenario-bootstrap intervals; SuR (a): every state counts toward the 20 N peak, "
        f"SuR (b): each push's first policy tick exempt. The grid on `val`; on `test_unseen` only the pair "
        f"chosen on `val` (gain {gain:g}, leak {leak:g}) and the calm defaults (gain {defaults.gain:g}, leak "
        f"{defaults.leak:g}). Machine: {machine_description()['processor']}, "
        f"{(time.perf_counter() - start) / 60:.1f} min for what this call ran.\n\n"
    )
    text = head + gains_markdown(rows)
    write_text_atomic(results.with_suffix(".md"), text)
    return text

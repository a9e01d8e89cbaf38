"""Closed-loop success and plan latency against the number of DDIM steps per plan.

A diffusion planner's latency is its DDIM step count times one network pass (``models.latency``). Fewer steps are only
worth having if the closed loop does not pay for them, so :func:`ddim_step_table` scores one trained
checkpoint on the same test scenarios at each step count (SuR, AHF, MHF with their 95% scenario-bootstrap
intervals) next to the median plan latency at batch 1, the figure a 10 Hz controller waits for.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from safediff_core.models.checkpoint import load_checkpoint
from safediff_core.models.latency import model_latency_ms
from safediff_core.paths import relative_to_root
from safediff_core.studies.seed_study import score_checkpoint

DDIM_STEPS = (1, 2, 4, 10)


def ddim_step_table(
    checkpoint: Path,
    method: str,
    steps: tuple[int, ...] = DDIM_STEPS,
    split: str = "test_unseen",
    episodes: int = 40,
    seed: int = 0,
    workers: int = 2,
    threads: int = 1,
) -> pd.DataFrame:
    """One row per step count: the closed loop on ``episodes`` scenarios of ``split`` (eager network)
    and the plan latency with ``threads`` torch threads, eager and traced. One thread is the faster
    at batch 1 on 2 cores: a second thread's synchronisation per small operator costs more than its
    share of the arithmetic saves (``benchmarks/results/ddim_steps_2threads.md`` against ``ddim_steps.md``)."""
    model, _, _ = load_checkpoint(Path(checkpoint))
    rows = []
    for k in steps:
        scores = score_checkpoint(Path(checkpoint), method, split, episodes, seed, workers, sample_steps=k)
        latency = {
            "plan_ms_p50": model_latency_ms(model, k, threads=threads),
            "plan_ms_p50_traced": model_latency_ms(model, k, threads=threads, traced=True),
        }
        rows.append({"ddim_steps": k, **latency, **scores})
    return pd.DataFrame(rows)


def ddim_step_record(
    checkpoint: Path, method: str, steps: tuple[int, ...] = DDIM_STEPS, episodes: int = 40, threads: int = 1
) -> dict:
    """:func:`ddim_step_table` on ``episodes`` ``test_unseen`` scenarios (base seed 0) as the record
    ``benchmarks/ddim_steps.py`` writes (the checkpoint relative to the project root)."""
    table = ddim_step_table(checkpoint, method, tuple(steps), episodes=episodes, threads=threads)
    rows = json.loads(table.to_json(orient="records"))
    where = {"split": "test_unseen", "episodes": episodes, "seed": 0, "threads": threads}
    return {"checkpoint": relative_to_root(checkpoint), "method": method, **where, "rows": rows}


def ddim_markdown(table: pd.DataFrame) -> str:
    """The table with each metric as ``value [low, high]``."""

    def cell(row, key: str, digits: int) -> str:
        low, high = row[f"{key}_ci"]
        return f"{row[key]:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"

    lines = [
        "| DDIM steps | plan ms (p50, batch 1) | traced | SuR (%) | AHF (N) | MHF (N) | failed episodes |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, row in table.iterrows():
        traced = f"{row['plan_ms_p50_traced']:.1f}" if "plan_ms_p50_traced" in row else "-"
        lines.append(
            f"| {row['ddim_steps']} | {row['plan_ms_p50']:.1f} | {traced} | {cell(row, 'SuR', 0)} | "
            f"{cell(row, 'AHF', 2)} | "
            f"{cell(row, 'MHF', 1)} | {row['failed_episodes']} |"
        )
    return "\n".join(lines) + "\n"


def _threads(n: int) -> str:
    return "1 thread" if n == 1 else f"{n} threads"


def ddim_record_markdown(record: dict) -> str:
    """The markdown of a record written by ``benchmarks/ddim_steps.py`` (figures, commit, machine);
    records from before ``threads`` was written were timed with 2."""
    figures, machine = record["figures"], record["machine"]
    return (
        f"DDIM steps against the closed loop: `{figures['checkpoint']}` ({figures['method']}), "
        f"{figures['episodes']} {figures['split']} scenarios (base seed {figures['seed']}), 95% scenario-bootstrap "
        f"intervals (the eager network); plan latency at batch 1, {_threads(figures.get('threads', 2))}, "
        f"eager and through the traced denoiser. Commit `{record['git_commit'][:12]}`, "
        f"{machine['cpu_count']} cores ({machine['processor']}), {record['wall_time_s']:.0f} s.\n\n"
        + ddim_markdown(pd.DataFrame(figures["rows"]))
    )

"""Every disturbance kind tried, on the same unseen-door scenarios for every method: calm, the setpoint
jump, the door push, the bump on the tool and the lean on it (``sim.disturbance``), each success rate
under both readings of the success rule ((a) every state counted, (b) each push's first tick exempt),
with 95% scenario-bootstrap intervals.

This is the record of which push poses the paper's second question (does a force-aware planner keep its
force low and still open the door where a force-blind one does not?), before notebook 05 is rebuilt on
the one chosen. Rows accumulate in a JSON (an interrupted run resumes; an evaluation is never redone).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate_once
from safediff_core.paths import eval_dir
from safediff_core.shipping import shipped_run
from safediff_core.studies.table1 import interval_scores, readings_cells
from safediff_core.task.methods import get_method, method_label
from safediff_core.task.regime import Regime
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import machine_description
from safediff_core.utils.results_log import ResultsLog

KINDS = ("calm", "target", "door_push", "tool_bump", "tool_lean")
"""``calm`` is no disturbance; the others are ``sim.disturbance.DISTURBANCE_KINDS`` at their calibrated sizes."""
REPORTED = ("SuR", "AHF", "MHF")


def run_kinds(
    methods: dict[str, Path | None],
    results: Path,
    eval_root: Path,
    kinds: tuple[str, ...] = KINDS,
    episodes: int = 40,
    workers: int = 2,
    scheduler: str | None = None,
) -> list[dict]:
    """Evaluate every (method, kind) on ``episodes`` ``test_unseen`` scenarios (base seed 0); ``methods``
    maps a method to its checkpoint (``None`` for a reference). Rows go to ``results`` after each one.
    ``scheduler``: the scenarios on that Dask cluster's workers instead of ``workers`` local ones."""
    log = ResultsLog(results, lambda row: (row["method"], row["kind"]))
    for method, checkpoint in methods.items():
        for kind in kinds:
            if (method, kind) in log:
                continue
            config = EvalConfig(
                method=method,
                split="test_unseen",
                episodes=episodes,
                regime=Regime(disturbance=None if kind == "calm" else kind),
                checkpoint=str(checkpoint) if checkpoint is not None else None,
                workers=workers,
                scheduler=scheduler,
                batch=20 if get_method(method).learned else 1,
            )
            with log.entry((method, kind)) as row:
                _, traces = evaluate_once(config, Path(eval_root) / f"kinds-{method}-{kind}", progress=False)
                row |= {"method": method, "kind": kind, "episodes": episodes}
                row |= interval_scores(traces, REPORTED, strict_success=True)
    return log.rows


def kinds_markdown(rows: list[dict], wall_s: float | None = None) -> str:
    """One table: a row per (method, kind), SuR under both readings, AHF and MHF, with intervals."""
    lines = [
        f"Every disturbance kind on {rows[0]['episodes'] if rows else 0} `test_unseen` scenarios (base seed 0, "
        "the same for every method), 95% scenario-bootstrap intervals. SuR (a): every state counts toward "
        "the 20 N peak; SuR (b): each push's first policy tick exempt (the setpoint jump: its displaced "
        f"states). Machine: {machine_description()['processor']}"
        + (f", {wall_s / 60:.1f} min." if wall_s is not None else "."),
        "",
        "| method | disturbance | SuR (a) % | SuR (b) % | AHF (N) | MHF (N) | commit |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {method_label(row['method'])} | {row['kind']} | {readings_cells(row)} | `{row['commit'][:8]}` |"
        )
    return "\n".join(lines) + "\n"


def main(
    artifacts: Path,
    results: Path,
    *,
    episodes: int = 40,
    kinds: Sequence[str] = KINDS,
    methods: Sequence[str] = ("oracle", "geometric", "admittance", "safediff", "safediff_v"),
    scheduler: str | None = None,
) -> str:
    """``benchmarks/disturbance_kinds.py``: every method (the learned ones as shipped at ``quick``) under
    each of ``kinds`` on the same ``episodes`` scenarios, into the results log ``results``; the markdown
    beside it is rewritten and returned."""
    checkpoints = {m: shipped_run("quick", m) if get_method(m).learned else None for m in methods}
    start = time.perf_counter()
    rows = run_kinds(checkpoints, results, eval_dir(artifacts, "quick"), tuple(kinds), episodes, scheduler=scheduler)
    text = kinds_markdown(rows, time.perf_counter() - start)
    write_text_atomic(results.with_suffix(".md"), text)
    return text

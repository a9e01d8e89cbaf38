"""The lean's size re-checked on ``val``: does the default 25 N lean pose the paper's second question on
scenarios no test choice has seen?

The default was set by its story (a firm push of a hand, ``sim.disturbance``) and first read on
``test_unseen`` records. Settings are chosen on ``val`` only, so this study asks the same question there,
with the criterion written before it ran: **25 N stays the default if, on 40 ``val`` scenarios (base
seed 0), the force-aware admittance planner leads the force-blind oracle by at least 15 SuR points under
reading (b)** (``studies.disturbance.POSED_SUR_POINTS``: the push poses the question); the sizes around
it (10-40 N) are the curve it sits on, and reading (a) is reported beside (b). Only the two non-learned
planners run, so nothing here can depend on a trained model.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate_once
from safediff_core.paths import eval_dir
from safediff_core.sim.disturbance import DEFAULT_KIND, DisturbanceConfig
from safediff_core.studies.disturbance import POSED_SUR_POINTS
from safediff_core.studies.table1 import interval_scores
from safediff_core.task.regime import Regime
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.results_log import ResultsLog

SIZES_N = (10.0, 15.0, 20.0, 25.0, 30.0, 40.0)
METHODS = ("oracle", "admittance")


def _key(row: dict) -> tuple:
    return (row["method"], row["lean_n"], row["split"], row["scenario_seed"])


def lean_sizes(
    results: Path,
    eval_root: Path,
    split: str = "val",
    episodes: int = 40,
    scenario_seed: int = 0,
    sizes: tuple[float, ...] = SIZES_N,
    workers: int = 2,
) -> list[dict]:
    """The oracle and the admittance planner under the lean at each of ``sizes`` (N) on ``episodes``
    scenarios of ``split``; one row each in the ``results`` log (resumable), both readings of success."""
    log = ResultsLog(results, _key)
    for size in sizes:
        for method in METHODS:
            row = {"method": method, "lean_n": size, "split": split, "scenario_seed": scenario_seed}
            if log.done(_key(row), episodes=episodes):
                continue
            with log.entry(_key(row)) as entry:
                regime = Regime(disturbance=DEFAULT_KIND, disturbance_size=size)
                config = EvalConfig(method, split, episodes, seed=scenario_seed, regime=regime, workers=workers)
                folder = Path(eval_root) / f"lean-size-{method}-{size:g}N-{split}-{scenario_seed}"
                _, traces = evaluate_once(config, folder, progress=False)
                entry |= row | {"episodes": episodes} | interval_scores(traces, ("SuR", "AHF"), strict_success=True)
    return log.rows


def lean_size_markdown(rows: list[dict], default_n: float = DisturbanceConfig().force_n) -> str:
    """A row per size: both planners' SuR (b), SuR (a) and AHF, the admittance planner's lead under
    each reading, and the verdict on the default."""
    by = {(r["method"], r["lean_n"], r["split"], r["scenario_seed"]): r for r in rows}
    lines = [
        "# The lean's size on `val`",
        "",
        "Rows of `benchmarks/results/lean_size.json` (`studies.lean_size`); SuR (b) exempts each push's first",
        "tick from the peak, (a) counts every state; the criterion (written before the run): the default stays",
        f"if the admittance planner leads the force-blind oracle by >= {POSED_SUR_POINTS:g} points under (b).",
        "",
        "| split (base seed) | lean (N) | oracle SuR (b) / (a) / AHF | admittance SuR (b) / (a) / AHF "
        "| lead (b) | lead (a) |",
        "|---|---|---|---|---|---|",
    ]
    verdicts = []
    for split, seed in sorted({(r["split"], r["scenario_seed"]) for r in rows}):
        for size in sorted({r["lean_n"] for r in rows if r["split"] == split and r["scenario_seed"] == seed}):
            oracle, admittance = by.get(("oracle", size, split, seed)), by.get(("admittance", size, split, seed))
            if oracle is None or admittance is None:
                continue
            cells = [f"{r['SuR']:.0f} / {r['SuR_a']:.0f} / {r['AHF']:.2f}" for r in (oracle, admittance)]
            lead_b, lead_a = admittance["SuR"] - oracle["SuR"], admittance["SuR_a"] - oracle["SuR_a"]
            lines.append(f"| {split} ({seed}) | {size:g} | {cells[0]} | {cells[1]} | {lead_b:+.0f} | {lead_a:+.0f} |")
            if size == default_n:
                posed = lead_b >= POSED_SUR_POINTS
                verdicts.append(
                    f"- `{split}` (base seed {seed}), {size:g} N: the admittance planner leads by {lead_b:.0f} points "
                    f"under (b), {lead_a:.0f} under (a): the default "
                    + ("**poses the question** and stays." if posed else "**does not pose the question**.")
                )
    return "\n".join([*lines, "", *verdicts]) + "\n"


def main(
    artifacts: Path,
    results: Path,
    *,
    split: str = "val",
    episodes: int = 40,
    scenario_seed: int = 0,
    sizes: Sequence[float] = SIZES_N,
) -> str:
    """``benchmarks/lean_size.py``: :func:`lean_sizes` into the results log ``results``; the markdown beside
    it is rewritten and returned."""
    rows = lean_sizes(results, eval_dir(artifacts, "quick"), split, episodes, scenario_seed, tuple(sizes))
    text = lean_size_markdown(rows)
    write_text_atomic(results.with_suffix(".md"), text)
    return text

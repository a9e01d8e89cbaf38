"""When does tactile calibration pay? The references and SafeDiff V / V+T (force intact and ablated) along an axis.

    python benchmarks/calibration_study.py --axis execute --values 1 2 4 8 --regime shipped
    python benchmarks/calibration_study.py --axis execute --values 1 8 --regime selected --seeds 0 1 2

``shipped``: the shipped ``quick`` models (checkpoints selected replanning every tick) at every value;
``selected``: V and V+T trained with the ``quick`` recipe per training seed, each checkpoint selected on
rollouts in the regime it is evaluated in (trained here where missing, ~5 min a run on 2 cores);
``dagger``: the ``selected`` models after one DAgger round in the same regime (their own closed loops,
executing as many planned states per plan, relabelled by the oracle; ``studies.dagger``).
Writes ``benchmarks/results/calibration_study.json`` (resumable, one row per evaluation) and ``.md``
(``safediff_core.studies.calibration``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from safediff_core.paths import ProjectPaths, eval_dir
from safediff_core.shipping import shipped_run
from safediff_core.studies.calibration import (
    AXES,
    calibration_markdown,
    dagger_runs,
    learned_variants,
    reference_variants,
    run_axis,
    selected_runs,
)
from safediff_core.utils.atomic import write_text_atomic

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--axis", default="execute", choices=AXES)
    parser.add_argument("--values", nargs="+", type=int, default=[1, 2, 4, 8])
    parser.add_argument("--regime", default="shipped", choices=("shipped", "selected", "dagger"))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], help="training seeds (regime selected)")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--references", nargs="*", default=["oracle", "admittance", "proprio", "geometric"])
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "calibration_study.json")
    args = parser.parse_args()

    def variants_at(value: int) -> list:
        variants = reference_variants(tuple(args.references))
        for seed in args.seeds:
            if args.regime == "shipped":
                runs = {m: shipped_run("quick", m) for m in ("safediff_v", "safediff")}
            else:
                runs = selected_runs(paths.artifacts, "quick", value, seed)
            if args.regime == "dagger":
                runs = dagger_runs(paths.artifacts, "quick", runs, value, seed)
            variants += learned_variants(runs, seed)
        return variants

    start = time.perf_counter()
    rows = run_axis(
        args.axis, tuple(args.values), variants_at, args.results, eval_dir(paths.artifacts, "quick"),
        episodes=args.episodes, regime=args.regime,
    )  # fmt: skip
    write_text_atomic(args.results.with_suffix(".md"), calibration_markdown(rows, time.perf_counter() - start))
    print(args.results.with_suffix(".md").read_text())

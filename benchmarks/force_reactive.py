"""The force-reactive study (``safediff_core.studies.force_reactive``): V and V+T trained on the
force-reactive demonstrator's demonstrations under the lean, evaluated calm and under the lean, V+T also
with its force replaced. Resumable: every cell is a row of the results log.

    python benchmarks/force_reactive.py --seeds 0 --selection calm --split val --episodes 40

Appends to ``benchmarks/results/force_reactive.json`` (and V+T's force sensitivity, with its teacher's, to
``force_reactive_sensitivity.json``) and rewrites ``force_reactive.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.force_reactive import (
    SELECTIONS,
    evaluate_runs,
    log_sensitivity,
    reactive_runs,
    study_markdown,
)
from safediff_core.utils.atomic import write_text_atomic

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], help="training seeds")
    parser.add_argument("--selection", default="calm", choices=tuple(SELECTIONS), help="where best/ is chosen")
    parser.add_argument("--split", default="val", help="val to choose; test_unseen only for a confirmation")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--scenario-seed", type=int, default=0, help="base seed of the evaluation scenarios")
    parser.add_argument("--epochs", type=int, default=None, help="train longer than the recipe")
    parser.add_argument("--methods", nargs="+", default=["safediff_v", "safediff"])
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "force_reactive.json")
    args = parser.parse_args()
    sensitivity = args.results.with_name(args.results.stem + "_sensitivity.json")
    for seed in args.seeds:
        runs = reactive_runs(paths.artifacts, "quick", seed, args.selection, tuple(args.methods), args.epochs)
        rows = evaluate_runs(
            args.results, paths.artifacts, "quick", runs, "reactive", args.selection, seed,
            split=args.split, episodes=args.episodes, scenario_seed=args.scenario_seed, epochs=args.epochs,
        )  # fmt: skip
        probes = []
        if "safediff" in runs:
            probes = log_sensitivity(
                sensitivity, runs["safediff"], "reactive", args.selection, seed, epochs=args.epochs
            )
        write_text_atomic(args.results.with_suffix(".md"), study_markdown(rows, probes))
    print(args.results.with_suffix(".md").read_text())

"""The force-reactive study (``safediff_core.studies.force_reactive``): V and V+T trained on the
force-reactive demonstrator's demonstrations under the lean, evaluated calm and under the lean, V+T also
with its force replaced. Resumable: every cell is a row of the results log.

    python benchmarks/force_reactive.py --seeds 0 --selection calm --split val --episodes 40

A confirmation on a test split is declared first (written and committed before any of its cells run),
then run with the same options:

    python benchmarks/force_reactive.py --declare --split test_unseen --scenario-seed S --episodes 150 \\
        --seeds 0 1 2 --selection lean --epochs 8 --labels reactive oracle
    python benchmarks/force_reactive.py --split test_unseen --scenario-seed S --episodes 150 \\
        --seeds 0 1 2 --selection lean --epochs 8 --labels reactive

Appends to ``benchmarks/results/force_reactive.json`` (and V+T's force sensitivity, with its teacher's, to
``force_reactive_sensitivity.json``) and rewrites ``force_reactive.md``; the declaration is
``force_reactive_confirmation.json`` (the first question's, ``--question q1``: ``force_reactive_q1_confirmation.json``).
``--references`` evaluates the non-learned planners on the same scenarios (nothing is trained or chosen);
``--lean-ticks`` reads the lean rows' saved traces into ``force_reactive_lean_ticks.json``: the harmful
force on each push's first tick, on the rest of the push and between pushes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths, eval_dir
from safediff_core.policies.demonstrators import DEMONSTRATORS
from safediff_core.studies.force_reactive import (
    LEARNERS,
    QUESTIONS,
    SELECTIONS,
    Confirmation,
    evaluate_references,
    evaluate_runs,
    lean_tick_forces,
    log_sensitivity,
    study_markdown,
    study_runs,
)
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.results_log import read_rows


def main(args: argparse.Namespace, paths: ProjectPaths) -> None:
    sensitivity = args.results.with_name(args.results.stem + "_sensitivity.json")
    lean_ticks = args.results.with_name(args.results.stem + "_lean_ticks.json")

    def markdown() -> None:
        text = study_markdown(read_rows(args.results), read_rows(sensitivity), read_rows(lean_ticks))
        write_text_atomic(args.results.with_suffix(".md"), text)

    if args.lean_ticks:  # a reading of the saved traces: nothing is evaluated again
        lean_tick_forces(lean_ticks, read_rows(args.results), eval_dir(paths.artifacts, "quick"))
        markdown()
        return
    question = "" if args.question == "q2" else f"_{args.question}"
    declaration = args.results.with_name(f"{args.results.stem}{question}_confirmation.json")
    if args.declare:
        confirmation = Confirmation(
            args.split, args.scenario_seed, args.episodes, tuple(args.seeds), tuple(args.labels), args.selection,
            args.epochs, tuple(args.methods), args.note,
        )  # fmt: skip
        record = confirmation.declare(declaration, read_rows(args.results))
        print(json.dumps(record, indent=2))
        return
    if args.references:  # the non-learned planners on the same scenarios: nothing trained, nothing chosen
        evaluate_references(
            args.results, paths.artifacts, "quick", args.split, args.episodes, args.scenario_seed,
            QUESTIONS[args.question],
        )  # fmt: skip
        markdown()
        return
    confirmation = Confirmation.read(declaration) if args.split != "val" else None
    for labels in args.labels:
        for seed in args.seeds:
            if confirmation is not None:
                confirmation.check(
                    args.split, args.scenario_seed, args.episodes, args.selection, args.epochs, labels, seed,
                    tuple(args.methods),
                )  # fmt: skip
            runs = study_runs(paths.artifacts, "quick", seed, args.selection, tuple(args.methods), args.epochs, labels)
            evaluate_runs(
                args.results, paths.artifacts, "quick", runs, labels, args.selection, seed, split=args.split,
                episodes=args.episodes, scenario_seed=args.scenario_seed, epochs=args.epochs,
                conditions=QUESTIONS[args.question],
            )  # fmt: skip
            if "safediff" in runs:
                log_sensitivity(
                    sensitivity, runs["safediff"], labels, args.selection, seed, epochs=args.epochs,
                    split=args.split, scenario_seed=args.scenario_seed,
                )  # fmt: skip
            markdown()
    print(args.results.with_suffix(".md").read_text())


if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], help="training seeds")
    parser.add_argument("--selection", default="calm", choices=tuple(SELECTIONS), help="where best/ is chosen")
    parser.add_argument("--split", default="val", help="val to choose; a test split only as declared")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--scenario-seed", type=int, default=0, help="base seed of the evaluation scenarios")
    parser.add_argument("--epochs", type=int, default=None, help="train longer than the recipe")
    parser.add_argument("--methods", nargs="+", default=list(LEARNERS))
    parser.add_argument("--labels", nargs="+", default=["reactive"], choices=tuple(DEMONSTRATORS))
    parser.add_argument(
        "--question", default="q2", choices=tuple(QUESTIONS), help="q2: calm and the lean; q1: calm, own plan errors"
    )
    parser.add_argument("--declare", action="store_true", help="declare the confirmation these options describe")
    parser.add_argument("--references", action="store_true", help="evaluate the non-learned references only")
    parser.add_argument("--lean-ticks", action="store_true", help="read the lean rows' saved traces: force per tick")
    parser.add_argument("--note", default="", help="with --declare: why these settings")
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "force_reactive.json")
    try:
        main(parser.parse_args(), paths)
    except ConfigError as err:
        sys.exit(f"force_reactive: {err}")

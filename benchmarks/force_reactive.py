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
force on each push's first tick, on the rest of the push and between pushes; ``--paired`` pairs each model
trained on the force-reactive labels with its twin on the oracle's, scenario by scenario, into
``force_reactive_paired.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths
from safediff_core.policies.demonstrators import DEMONSTRATORS
from safediff_core.studies.force_reactive import LEARNERS, QUESTIONS, SELECTIONS, main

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
    parser.add_argument("--paired", action="store_true", help="the two labels' models paired on their saved traces")
    parser.add_argument("--note", default="", help="with --declare: why these settings")
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "force_reactive.json")
    try:
        print(main(paths.artifacts, **vars(parser.parse_args())))
    except ConfigError as err:
        sys.exit(f"force_reactive: {err}")

"""Closed-loop probes of a trained planner: which part of the policy carries its harmful force.

    python benchmarks/closed_loop_probe.py RUN_DIR [--split test_unseen] [--episodes 20]

Runs the variants of ``safediff_core.studies.closed_loop_probe`` (force zeroed, zero start
noise, oracle orientation, several states executed per plan) on the same scenarios and writes
``benchmarks/results/closed_loop_probe-<run>.{json,md}`` with the commit and the machine
(``write_closed_loop_probe``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.closed_loop_probe import write_closed_loop_probe

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", type=Path, help="run directory (its best/) or checkpoint folder")
    parser.add_argument("--split", default="test_unseen")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--name", help="results file stem (default: the run folder's name)")
    args = parser.parse_args()
    name = args.name or args.checkpoint.resolve().name
    out = ProjectPaths.find().benchmark_results / f"closed_loop_probe-{name}"
    record = write_closed_loop_probe(args.checkpoint, out, args.split, args.episodes, args.seed)
    print(json.dumps(record["rows"], indent=1))

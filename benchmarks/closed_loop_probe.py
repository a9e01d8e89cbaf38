"""Closed-loop probes of a trained planner: which part of the policy carries its harmful force.

    python benchmarks/closed_loop_probe.py RUN_DIR [--split test_unseen] [--episodes 20]

Runs the variants of ``safediff_core.studies.closed_loop_probe`` (force zeroed, zero start
noise, oracle orientation, several states executed per plan) on the same scenarios and writes
``benchmarks/results/closed_loop_probe-<run>.{json,md}`` with the commit and the machine.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from safediff_core.studies.closed_loop_probe import closed_loop_probe
from safediff_core.utils.atomic import write_json_atomic, write_text_atomic
from safediff_core.utils.provenance import git_commit, machine_description

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", type=Path, help="run directory (its best/) or checkpoint folder")
    parser.add_argument("--split", default="test_unseen")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--name", help="results file stem (default: the run folder's name)")
    args = parser.parse_args()
    start = time.perf_counter()
    table = closed_loop_probe(args.checkpoint, args.split, args.episodes, args.seed)
    name = args.name or args.checkpoint.resolve().name
    out = Path(__file__).parent / "results" / f"closed_loop_probe-{name}"
    record = {
        "checkpoint": str(args.checkpoint),
        "split": args.split,
        "episodes": args.episodes,
        "seed": args.seed,
        "commit": git_commit(),
        "machine": machine_description(),
        "wall_time_s": round(time.perf_counter() - start, 1),
        "rows": table.to_dict(orient="records"),
    }
    write_json_atomic(out.with_suffix(".json"), record)
    header = (
        f"Closed-loop probe of `{name}` on {args.episodes} {args.split} scenarios (base seed {args.seed}), "
        f"commit `{record['commit'][:12]}`.\n\n"
    )
    write_text_atomic(out.with_suffix(".md"), header + table.to_markdown(index=False, floatfmt=".2f") + "\n")
    print(json.dumps(record["rows"], indent=1))

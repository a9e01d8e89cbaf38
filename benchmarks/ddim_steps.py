"""Closed-loop success and plan latency of one trained diffusion planner against its DDIM steps.

    python benchmarks/ddim_steps.py --checkpoint artifacts/quick/seed_study/safediff-cpu-x0-s0 --method safediff

Writes ``benchmarks/results/ddim_steps.json`` (rows, checkpoint, commit, machine, wall time) and ``.md``
(see ``safediff_core.perf.ddim_steps``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from safediff_core.perf.ddim_steps import DDIM_STEPS, ddim_record_markdown, ddim_step_table
from safediff_core.perf.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--method", default="safediff")
    parser.add_argument("--steps", type=int, nargs="+", default=list(DDIM_STEPS))
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--threads", type=int, default=1, help="torch threads while timing plans")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "ddim_steps.json")
    args = parser.parse_args()

    def measure() -> dict:
        table = ddim_step_table(
            args.checkpoint, args.method, tuple(args.steps), episodes=args.episodes, threads=args.threads
        )
        rows = json.loads(table.to_json(orient="records"))
        where = {"split": "test_unseen", "episodes": args.episodes, "seed": 0, "threads": args.threads}
        return {"checkpoint": str(args.checkpoint), "method": args.method, **where, "rows": rows}

    write_measurement(args.out, measure, ddim_record_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

"""Closed-loop success and plan latency of one trained diffusion planner against its DDIM steps.

    python benchmarks/ddim_steps.py --checkpoint artifacts/quick/seed_study/safediff-cpu-x0-s0 --method safediff

Writes ``benchmarks/results/ddim_steps.json`` (rows, checkpoint, commit, machine, wall time) and ``.md``
(``safediff_core.studies.ddim_steps.ddim_step_record``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.ddim_steps import DDIM_STEPS, ddim_record_markdown, ddim_step_record
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--method", default="safediff")
    parser.add_argument("--steps", type=int, nargs="+", default=list(DDIM_STEPS))
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--threads", type=int, default=1, help="torch threads while timing plans")
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "ddim_steps.json")
    args = parser.parse_args()

    def measure() -> dict:
        return ddim_step_record(args.checkpoint, args.method, tuple(args.steps), args.episodes, args.threads)

    write_measurement(args.out, measure, ddim_record_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

"""Where ``make reproduce`` spent its time in each of several checkouts, side by side.

    python benchmarks/reproduce_times.py /tmp/before /tmp/after --walls 2049 2189

Each ROOT is a clean clone that ran ``make reproduce``; reads its executed notebooks and training logs
(``safediff_core.perf.reproduce_times``) and writes the JSON and a markdown table beside it.
``--walls``: each command's whole wall time in seconds as its caller timed it (bootstrap and kernel
start-ups included), which the checkout does not record.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.perf.reproduce_times import reproduce_times, reproduce_times_markdown
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("roots", type=Path, nargs="+")
    parser.add_argument("--walls", type=float, nargs="+", help="each make reproduce's wall time (s), in order")
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "reproduce_times.json")
    args = parser.parse_args()
    walls = args.walls or [None] * len(args.roots)
    if len(walls) != len(args.roots):
        parser.error(f"--walls gives {len(walls)} times for {len(args.roots)} checkouts")
    runs = [reproduce_times(root, wall_s=wall) for root, wall in zip(args.roots, walls, strict=True)]
    write_measurement(args.out, lambda: {"runs": runs}, reproduce_times_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

"""One commit's Table 1 from ``make reproduce`` on two kinds of CPU, side by side.

    python benchmarks/machine_types.py OTHER/figures --ours-cpu "..." --other-cpu "..."

Writes ``benchmarks/results/machine_types.json`` and ``.md`` (``safediff_core.perf.machine_types``):
per split and method the success rate and mean harmful force on both machines, and which rows are
bit-identical.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.perf.machine_types import machine_comparison, machine_comparison_markdown
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("other", type=Path, help="the other machine's figures/ folder")
    parser.add_argument("--ours", type=Path, default=paths.figures)
    parser.add_argument("--ours-cpu", help="the committed run's CPU, where its provenance does not name it")
    parser.add_argument("--other-cpu", help="the other run's CPU, where its provenance does not name it")
    parser.add_argument("--out", type=Path, default=paths.benchmark_results / "machine_types.json")
    args = parser.parse_args()
    compare = lambda: machine_comparison(args.ours, args.other, args.ours_cpu, args.other_cpu)  # noqa: E731
    write_measurement(args.out, compare, machine_comparison_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

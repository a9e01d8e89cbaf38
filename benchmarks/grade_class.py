"""How long ``grade`` takes for a class (``safediff_core.perf.grading``).

    python benchmarks/grade_class.py --students 30 --jobs 2

Writes ``benchmarks/results/grade_class.{json,md}`` (commit, machine, wall time).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.perf.grading import class_grading_time, grading_markdown
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--students", type=int, default=30)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "grade_class.json")
    args = parser.parse_args()
    write_measurement(args.out, lambda: class_grading_time(args.students, args.jobs), grading_markdown)
    print(args.out.with_suffix(".md").read_text())

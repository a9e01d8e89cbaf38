"""Table 2's evaluations one after another and on one pool of workers (``evaluate_many``).

    python benchmarks/evaluation_pool.py        # ~6 min on 2 cores (two rounds), the shipped quick models

Writes ``benchmarks/results/evaluation_pool.json`` and ``.md``
(``safediff_core.perf.evaluation_pool.evaluation_pool_cost``): both wall times and whether every
cell's traces are the same both ways.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.perf.evaluation_pool import evaluation_pool_cost, evaluation_pool_markdown
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "evaluation_pool.json")
    args = parser.parse_args()
    write_measurement(args.out, evaluation_pool_cost, evaluation_pool_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

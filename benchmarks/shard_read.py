"""What the shard checksums cost in read throughput and in ``generate``'s completeness scan.

    python benchmarks/shard_read.py

Writes ``benchmarks/results/shard_read.json`` and ``.md`` (``safediff_core.perf.shard_read.shard_read_cost``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.perf.shard_read import shard_read_cost, shard_read_markdown
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "shard_read.json")
    args = parser.parse_args()
    write_measurement(args.out, lambda: shard_read_cost(args.repeats), shard_read_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

"""The lean's size re-checked on ``val`` (``safediff_core.studies.lean_size``).

    python benchmarks/lean_size.py --split val --episodes 40

Appends to ``benchmarks/results/lean_size.json`` and rewrites ``lean_size.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths, eval_dir
from safediff_core.studies.lean_size import SIZES_N, lean_size_markdown, lean_sizes
from safediff_core.utils.atomic import write_text_atomic

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="val")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--scenario-seed", type=int, default=0)
    parser.add_argument("--sizes", nargs="+", type=float, default=list(SIZES_N))
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "lean_size.json")
    args = parser.parse_args()
    rows = lean_sizes(
        args.results, eval_dir(paths.artifacts, "quick"), args.split, args.episodes, args.scenario_seed,
        tuple(args.sizes),
    )  # fmt: skip
    write_text_atomic(args.results.with_suffix(".md"), lean_size_markdown(rows))
    print(args.results.with_suffix(".md").read_text())

"""The lean's size re-checked on ``val`` (``safediff_core.studies.lean_size``).

    python benchmarks/lean_size.py --split val --episodes 40

Appends to ``benchmarks/results/lean_size.json`` and rewrites ``lean_size.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.lean_size import SIZES_N, main

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="val")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--scenario-seed", type=int, default=0)
    parser.add_argument("--sizes", nargs="+", type=float, default=list(SIZES_N))
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "lean_size.json")
    print(main(paths.artifacts, **vars(parser.parse_args())))

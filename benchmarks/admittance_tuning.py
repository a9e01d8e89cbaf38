"""The admittance planner's gain and leak under the default push (the 25 N lean), tuned on ``val`` only.

    python benchmarks/admittance_tuning.py --gains 0.5 0.8 1.0 --leaks 0.02 0.1 0.3

Scores every pair on 40 ``val`` scenarios, picks the best (SuR under reading (b), then AHF), scores
that pair and the defaults on 40 ``test_unseen`` scenarios, and writes
``benchmarks/results/admittance_gains.{json,md}`` (resumable; ``safediff_core.studies.admittance_tuning``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.admittance_tuning import main

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gains", nargs="+", type=float, default=[0.5, 0.8, 1.0])
    parser.add_argument("--leaks", nargs="+", type=float, default=[0.02, 0.1, 0.3])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "admittance_gains.json")
    print(main(**vars(parser.parse_args())))

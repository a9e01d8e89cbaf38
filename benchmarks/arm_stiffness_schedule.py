"""The arc followers' lead schedule on stiffer arms, fitted on the oracle on ``val`` only.

    python benchmarks/arm_stiffness_schedule.py                     # ~6 min on 2 cores

Scores the oracle with the lead scaled by r**a and the speed regulator's gain by r**b (r the
series-stiffness ratio of the paper's arm to the stiffer one) for every (a, b) of the grid on 40
``val`` scenarios at 5 and 8 kN/m, picks the pair by the criterion of ``studies.arm_schedule`` (every
door open on every arm, then the paper's arm's pace), then scores the chosen pair and today's schedule
(a = b = 0) on 150 ``test_unseen`` scenarios on each arm. Writes
``benchmarks/results/arm_stiffness_schedule.{json,md}`` (resumable).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.arm_schedule import main

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arms", nargs="+", type=float, default=[3000.0, 5000.0, 8000.0])
    parser.add_argument("--lead-exponents", nargs="+", type=float, default=[0.4, 0.5, 0.6])
    parser.add_argument("--gain-exponents", nargs="+", type=float, default=[2.0, 3.0, 4.0])
    parser.add_argument("--episodes", type=int, default=40, help="val scenarios per fit cell")
    parser.add_argument("--test-episodes", type=int, default=150)
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "arm_stiffness_schedule.json")
    print(main(**vars(parser.parse_args())))

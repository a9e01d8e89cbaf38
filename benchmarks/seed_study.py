"""Train learned methods from several training seeds at a profile and score each on the test scenarios.

    python benchmarks/seed_study.py --runs safediff:0,1,2 safediff_v:0,1,2 --variant cpu

Each run trains on the profile's dataset (``artifacts/<profile>/dataset-*``, generated if missing) and
its selected and last checkpoints are evaluated on 40 ``test_unseen`` scenarios (base seed 0, Table
1's; ``--split`` and ``--episodes`` choose others). Rows accumulate in
``benchmarks/results/seed_study.json`` (a finished run is never redone); ``seed_study.md`` is
rewritten from them (``safediff_core.studies.seed_study.run_study``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.seed_study import STUDY_VARIANTS, main

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="METHOD:SEED[,SEED...]")
    parser.add_argument("--variant", choices=sorted(STUDY_VARIANTS), default="cpu")
    parser.add_argument("--tag", default="", help="appended to the variant's name (a run folder of its own)")
    parser.add_argument("--epochs", type=int, help="instead of the profile's")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--split", default="test_unseen", help="the test split each run is scored on")
    parser.add_argument("--episodes", type=int, default=40, help="scenarios of --split (base seed 0)")
    parser.add_argument("--artifacts", type=Path, default=paths.artifacts)
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "seed_study.json")
    print(main(**vars(parser.parse_args())))

"""Every disturbance kind on the same unseen-door scenarios: the references and the shipped SafeDiff V and V+T.

    python benchmarks/disturbance_kinds.py --episodes 40

Writes ``benchmarks/results/disturbance_kinds.json`` (resumable) and ``.md``
(``safediff_core.studies.disturbance_kinds.run_kinds``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.studies.disturbance_kinds import KINDS, main

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--kinds", nargs="+", default=list(KINDS))
    parser.add_argument("--methods", nargs="+", default=["oracle", "geometric", "admittance", "safediff", "safediff_v"])
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "disturbance_kinds.json")
    parser.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask scheduler: the evaluations run there")
    print(main(paths.artifacts, **vars(parser.parse_args())))

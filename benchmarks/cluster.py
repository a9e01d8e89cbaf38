"""Evaluation and a reduced seed table through a Dask ``LocalCluster`` against the local pool.

    python benchmarks/cluster.py                       # both parts (~25 min on 2 cores)
    python benchmarks/cluster.py --parts evaluation    # the throughput alone (~5 min)

Writes ``benchmarks/results/cluster_<part>.json`` and ``.md`` per part (``safediff_core.perf.cluster``): the
steady-state evaluation rate of the shipped ``quick`` V+T model through two local worker processes
and through a two-worker ``LocalCluster`` (target: the cluster within 15 %), with the cluster's
start-up apart, and the wall time of a reduced seed table (the oracle, and See-Hear-Feel from two
training seeds), trained and evaluated from nothing on 1 and 2 local workers and on the cluster.
Needs the cluster extra.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.perf.cluster import PARTS, main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--parts", nargs="+", choices=sorted(PARTS), default=list(PARTS))
    parser.add_argument("--results", type=Path, default=ProjectPaths.find().benchmark_results)
    print(main(**vars(parser.parse_args())))

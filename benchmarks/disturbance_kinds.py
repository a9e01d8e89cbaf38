"""Every disturbance kind on the same unseen-door scenarios: the references and the shipped SafeDiff V and V+T.

    python benchmarks/disturbance_kinds.py --episodes 40

Writes ``benchmarks/results/disturbance_kinds.json`` (resumable) and ``.md``
(``safediff_core.studies.disturbance_kinds.run_kinds``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from safediff_core.paths import ProjectPaths, eval_dir
from safediff_core.shipping import shipped_run
from safediff_core.studies.disturbance_kinds import KINDS, kinds_markdown, run_kinds
from safediff_core.utils.atomic import write_text_atomic

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--kinds", nargs="+", default=list(KINDS))
    parser.add_argument("--methods", nargs="+", default=["oracle", "geometric", "admittance", "safediff", "safediff_v"])
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "disturbance_kinds.json")
    parser.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask scheduler: the evaluations run there")
    args = parser.parse_args()
    methods = {m: shipped_run("quick", m) if m.startswith("safediff") else None for m in args.methods}
    start = time.perf_counter()
    rows = run_kinds(
        methods,
        args.results,
        eval_dir(paths.artifacts, "quick"),
        tuple(args.kinds),
        args.episodes,
        scheduler=args.scheduler,
    )
    write_text_atomic(args.results.with_suffix(".md"), kinds_markdown(rows, time.perf_counter() - start))
    print(args.results.with_suffix(".md").read_text())

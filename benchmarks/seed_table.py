"""Table 1 over training seeds at a profile: every learned method trained from each of its seeds.

    python benchmarks/seed_table.py --profile full
    python benchmarks/seed_table.py --profile full --disturbance-kind tool_lean --splits test_unseen \
        --methods oracle geometric admittance proprio safediff_v safediff --force-ablations mean other

Trains every learned method from the profile's training seeds (``full``: 0, 1, 2) on the profile's
dataset (generated if missing; finished trainings are reused from ``artifacts/<profile>/runs``),
scores each selected checkpoint and the non-learned references on the profile's scenarios of both
test splits (``full``: 150 each, base seed 0), and writes ``benchmarks/results/seed_table_<profile>.json``
after every evaluation (an interrupted run resumes), and ``.md`` and ``.png`` (every seed's SuR and
AHF with its interval, the paper's beside them) at the end (see ``safediff_core.studies.seed_table``).
The second command is notebook 05's table: the same runs under the periodic lean on the arm, V+T also
with its force ablated, into ``seed_table_full_tool_lean.*``. With ``--scheduler tcp://HOST:PORT`` the
trainings and evaluations run on that Dask cluster's workers (``--artifacts`` on a filesystem they
share; ``docs/usage.md``'s "On a cluster").
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.studies.seed_table import main
from safediff_core.viz.benchmark_plots import plot_seed_table

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", default="full")
    parser.add_argument("--seeds", type=int, nargs="+", help="training seeds instead of the profile's")
    parser.add_argument("--episodes", type=int, help="scenarios per split instead of the profile's")
    parser.add_argument("--artifacts", type=Path, default=Path("artifacts"))
    parser.add_argument("--results", type=Path, help="default: benchmarks/results/seed_table_<profile>[_<kind>].json")
    parser.add_argument("--methods", nargs="+", help="default: every method")
    parser.add_argument("--splits", nargs="+", help="default: both test splits")
    parser.add_argument("--disturbance-kind", help="every evaluation under this periodic disturbance")
    parser.add_argument("--force-ablations", nargs="*", default=[], help="V+T also with its force replaced so")
    parser.add_argument(
        "--scheduler", help="tcp://HOST:PORT of a Dask scheduler: train and evaluate there (shared --artifacts)"
    )
    start = time.perf_counter()
    try:
        results, rows = main(**vars(parser.parse_args()))
    except ConfigError as error:
        parser.error(str(error))
    plot_seed_table(rows).savefig(results.with_suffix(".png"), dpi=110, bbox_inches="tight")
    print(f"{len(rows)} rows in {results} ({(time.perf_counter() - start) / 60:.1f} min)")

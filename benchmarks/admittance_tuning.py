"""The admittance planner's gain and leak under the default push (the 25 N lean), tuned on ``val`` only.

    python benchmarks/admittance_tuning.py --gains 0.5 0.8 1.0 --leaks 0.02 0.1 0.3

Scores every pair on 40 ``val`` scenarios, picks the best (SuR under reading (b), then AHF), scores
that pair and the defaults on 40 ``test_unseen`` scenarios, and writes
``benchmarks/results/admittance_gains.{json,md}`` (resumable; ``safediff_core.studies.admittance_tuning``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.policies import AdmittanceConfig
from safediff_core.studies.admittance_tuning import best_gains, gain_grid, gains_markdown
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import machine_description

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gains", nargs="+", type=float, default=[0.5, 0.8, 1.0])
    parser.add_argument("--leaks", nargs="+", type=float, default=[0.02, 0.1, 0.3])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "admittance_gains.json")
    args = parser.parse_args()
    start = time.perf_counter()
    rows = gain_grid(tuple(args.gains), tuple(args.leaks), args.results, "val", args.episodes)
    gain, leak = best_gains(rows)
    defaults = AdmittanceConfig()
    for pair in {(gain, leak), (defaults.gain, defaults.leak)}:
        rows = gain_grid((pair[0],), (pair[1],), args.results, "test_unseen", args.episodes)
    head = (
        f"The admittance planner under the periodic 25 N lean on the arm, {args.episodes} scenarios per row "
        f"(base seed 0), 95% scenario-bootstrap intervals; SuR (a): every state counts toward the 20 N peak, "
        f"SuR (b): each push's first policy tick exempt. The grid on `val`; on `test_unseen` only the pair "
        f"chosen on `val` (gain {gain:g}, leak {leak:g}) and the calm defaults (gain {defaults.gain:g}, leak "
        f"{defaults.leak:g}). Machine: {machine_description()['processor']}, "
        f"{(time.perf_counter() - start) / 60:.1f} min for what this call ran.\n\n"
    )
    write_text_atomic(args.results.with_suffix(".md"), head + gains_markdown(rows))
    print(args.results.with_suffix(".md").read_text())

"""Where a learned evaluation scenario's time goes, part by part, in process and through the pool.

    python benchmarks/scenario_profile.py --method safediff --scenarios 20

Writes ``benchmarks/results/scenario_profile.json`` and ``.md`` (``safediff_core.perf.scenario_profile``).
Run it on a quiet machine: every part is a wall time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths
from safediff_core.perf.scenario_profile import scenario_profile, scenario_profile_markdown
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", default="safediff")
    parser.add_argument("--scenarios", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "scenario_profile.json")
    args = parser.parse_args()
    try:
        measure = lambda: scenario_profile(args.method, args.scenarios, args.seed)  # noqa: E731
        write_measurement(args.out, measure, scenario_profile_markdown)
    except ConfigError as err:
        sys.exit(f"scenario_profile: {err}")
    print(args.out.with_suffix(".md").read_text())

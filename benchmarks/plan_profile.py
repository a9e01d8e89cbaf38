"""Where SafeDiff's plan latency goes: profile, kernel floor, weights, the network captured as a graph.

Writes ``benchmarks/results/plan_profile.json`` and ``.md`` (see ``safediff_core.perf.plan_profile``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.perf.plan_profile import write_plan_profile

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "plan_profile.json")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    record = write_plan_profile(args.out, args.threads)
    print(Path(args.out).with_suffix(".md").read_text())

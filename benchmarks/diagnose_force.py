"""Does the force history tell a planner where the safe states are? The linear force probe of
``safediff_core.studies.diagnosis`` on demonstrations with the rigid and with the compliant grasp.

Writes ``benchmarks/results/force_probe.json`` and ``.md`` (commit, machine, wall time).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.perf.measurement import write_measurement
from safediff_core.studies.diagnosis import grasp_probe, grasp_probe_markdown

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "force_probe.json")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    write_measurement(args.out, lambda: grasp_probe(args.episodes, args.seed), grasp_probe_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

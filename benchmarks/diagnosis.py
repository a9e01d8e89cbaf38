"""Does the force history tell a planner where the safe states are? The linear force probe of
``safediff_core.studies.diagnosis`` on demonstrations with the rigid and with the compliant grasp.

Writes ``benchmarks/results/force_probe.json`` and ``.md`` (commit, machine, wall time). With
``--arms 3000 8000``: what the labels teach per newton on each arm instead
(``force_probe_arms.json`` / ``.md``, ``studies.diagnosis.arm_label_slopes``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.studies.diagnosis import (
    arm_label_slopes,
    arm_label_slopes_markdown,
    grasp_probe,
    grasp_probe_markdown,
)
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "force_probe.json")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--arms", nargs="+", type=float, help="arm stiffness means (N/m): the label slopes per arm")
    args = parser.parse_args()
    if args.arms:
        out = args.out.with_name(args.out.stem + "_arms.json")
        write_measurement(
            out, lambda: arm_label_slopes(tuple(args.arms), args.episodes, args.seed), arm_label_slopes_markdown
        )
    else:
        out = args.out
        write_measurement(out, lambda: grasp_probe(args.episodes, args.seed), grasp_probe_markdown)
    print(Path(out).with_suffix(".md").read_text())

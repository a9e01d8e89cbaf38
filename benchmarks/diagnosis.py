"""Does the force history tell a planner where the safe states are? The linear force probe of
``safediff_core.studies.diagnosis`` on demonstrations with the rigid and with the compliant grasp.

Writes ``benchmarks/results/force_probe.json`` and ``.md`` (commit, machine, wall time). With
``--arms 3000 8000``: what the labels teach per newton on each arm instead
(``force_probe_arms.json`` / ``.md``, ``studies.diagnosis.arm_label_slopes``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.studies.diagnosis import main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "force_probe.json")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--arms", nargs="+", type=float, help="arm stiffness means (N/m): the label slopes per arm")
    print(main(**vars(parser.parse_args())))

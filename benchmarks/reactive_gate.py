"""The force-reactive demonstrator's gate, before any model trains on its labels
(``safediff_core.studies.reactive_gate``: its closed loop calm and under the lean on ``val``, the law's
gains chosen there, then the probe of its labels and their slope against the force).

    python benchmarks/reactive_gate.py --episodes 100 --probe-episodes 96

Writes ``benchmarks/results/reactive_gate.json`` and ``.md`` (commit, machine, wall time).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.studies.reactive_gate import gate_markdown, run_gate
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "reactive_gate.json")
    parser.add_argument("--episodes", type=int, default=100, help="val scenarios per closed loop")
    parser.add_argument("--probe-episodes", type=int, default=96, help="demonstrations per probe")
    parser.add_argument("--seed", type=int, default=0, help="base seed of the val and train scenarios")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    write_measurement(
        args.out, lambda: run_gate(args.episodes, args.probe_episodes, args.seed, args.workers), gate_markdown
    )
    print(args.out.with_suffix(".md").read_text())

"""Calibrate the physics pushes of the disturbance test by what they do to a free body.

    python benchmarks/push_calibration.py

Writes ``benchmarks/results/push_calibration.json`` and ``.md``
(``safediff_core.studies.push_calibration.calibration_table``); ``sim.disturbance.PUSH_DEFAULTS`` takes
each kind's median impulse from it, and a test measures the 3 cm again.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.sim.disturbance import disturbance_of_kind
from safediff_core.studies.push_calibration import calibration_markdown, calibration_table, free_travel
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "push_calibration.json")
    args = parser.parse_args()

    def measure() -> dict:
        lean = free_travel(disturbance_of_kind("tool_lean"), 36, 5.5, 5.5)
        return {"rows": calibration_table(), "lean_free_travel_m": lean}

    write_measurement(args.out, measure, calibration_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

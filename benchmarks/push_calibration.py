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
from safediff_core.studies.push_calibration import main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "push_calibration.json")
    print(main(**vars(parser.parse_args())))

"""The one-pass students against their DDIM teachers on the stress doors (``safediff_core.studies.student_stress``).

    python benchmarks/student_stress.py --episodes 150

Trains the ``quick`` teachers and students where missing (training seed 0, the runs ``make reproduce``
ships), then writes ``benchmarks/results/student_stress.json`` and ``.md``; the scenarios' base seed is
declared in ``student_stress_declaration.json`` before the first cell.
"""

from __future__ import annotations

import argparse

from safediff_core.paths import ProjectPaths
from safediff_core.studies.student_stress import main

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=150)
    print(main(paths.artifacts, paths.benchmark_results, **vars(parser.parse_args())))

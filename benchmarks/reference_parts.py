"""Which part of the force-aware reference answers a regime: the arc fit or the force relief?

    python benchmarks/reference_parts.py --values 1 8
    python benchmarks/reference_parts.py --values 1 --lean 25

The admittance planner with its force relief off (gain 0) and with its arc fit held at the prior,
beside the whole planner, and under a lean the oracle that compensates each push once it has begun
(privileged), on the calibration study's 40 ``test_unseen`` scenarios; writes
``benchmarks/results/reference_parts.{json,md}`` (``safediff_core.studies.reference_parts``).
"""

from __future__ import annotations

import argparse

from safediff_core.paths import ProjectPaths
from safediff_core.studies.reference_parts import main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--values", nargs="+", type=int, default=[1, 8], help="planned states executed per plan")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--lean", type=float, default=None, help="a lean on the tool of this force (N)")
    print(main(ProjectPaths.find().benchmark_results / "reference_parts", **vars(parser.parse_args())))

"""Samplers against the closed loop: DDIM at 1, 2 and 10 steps of the shipped model, and the one- or
two-pass candidates trained here on a student-size network (DDIM and flow matching from scratch, a
student distilled from the shipped model), on the same unseen scenarios, with traced plan latency
and differences paired by scenario against DDIM-2.

    python benchmarks/samplers.py --method safediff --episodes 150
    python benchmarks/samplers.py --method safediff --variants distilled --epochs 1 --ddim-steps 2 \
        --teacher RUN_OF_THE_TEACHER --student RUN_OF_THE_TWO_EPOCH_STUDENT   # a one-epoch student

Trains what is missing into ``artifacts/quick/sampler_study/<method>-<variant>`` (resumable; the
``quick`` dataset must exist: ``make data`` or any notebook makes it), then writes
``benchmarks/results/samplers_<method>.json`` and ``.md`` (``safediff_core.studies.samplers``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths
from safediff_core.studies.samplers import SAMPLER_VARIANTS, main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", default="safediff", help="safediff or safediff_v")
    parser.add_argument("--teacher", type=Path, default=None, help="default: the shipped quick model of --method")
    parser.add_argument("--episodes", type=int, default=150)
    parser.add_argument("--seed", type=int, default=0, help="training seed of the candidates")
    parser.add_argument("--variants", nargs="+", default=list(SAMPLER_VARIANTS), choices=SAMPLER_VARIANTS)
    parser.add_argument("--epochs", type=int, default=None, help="the candidates' epochs (default: the recipe's)")
    parser.add_argument(
        "--ddim-steps", type=int, nargs="+", default=[1, 2, 10], help="the teacher's rows (2 is the reference)"
    )
    parser.add_argument("--student", type=Path, default=None, help="a distilled checkpoint to score beside them")
    paths = ProjectPaths.find()
    try:
        print(main(paths.artifacts, paths.benchmark_results, **vars(parser.parse_args())))
    except ConfigError as err:
        sys.exit(f"samplers: {err}")

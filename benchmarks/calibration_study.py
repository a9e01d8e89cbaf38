"""When does tactile calibration pay? The references and SafeDiff V / V+T (force intact and ablated) along an axis.

    python benchmarks/calibration_study.py --axis execute --values 1 2 4 8 --training shipped
    python benchmarks/calibration_study.py --axis execute --values 1 8 --training selected --seeds 0 1 2
    python benchmarks/calibration_study.py --axis arm_stiffness --values 3000 5000 8000 --training stiff
    python benchmarks/calibration_study.py --axis grasp_shift_mm --values -40 0 40 --training shipped

``--training`` names how V and V+T are trained (``studies.calibration.TRAININGS``: the shipped models,
or trained here where missing, ~5 min a run on 2 cores).
Writes ``benchmarks/results/calibration_study.json`` (resumable, one row per evaluation) and ``.md``
(``safediff_core.studies.calibration``), the figure of the axis and training run
(``calibration_study_<axis>_<training>.png``), and the force sensitivity of each V+T model in its regime to
``calibration_study_sensitivity.json`` (``studies.force_use``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths
from safediff_core.studies.calibration import AXES, TRAININGS, main
from safediff_core.utils.atomic import atomic_path
from safediff_core.viz.benchmark_plots import plot_calibration_axis

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--axis", default="execute", choices=AXES)
    parser.add_argument(
        "--values",
        nargs="+",
        type=int,
        default=[1, 2, 4, 8],
        help="axis points (lean_n: N, arm_stiffness: N/m, grasp_shift_mm: mm)",
    )
    parser.add_argument("--training", default="shipped", choices=TRAININGS, help="how the learned planners are trained")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], help="training seeds (training selected)")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--references", nargs="*", default=["oracle", "admittance", "proprio", "geometric"])
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "calibration_study.json")
    parser.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask scheduler: the evaluations run there")
    args = parser.parse_args()
    try:
        rows = main(paths.artifacts, **vars(args))
    except ConfigError as err:
        sys.exit(f"calibration_study: {err}")
    figure = args.results.with_name(f"{args.results.stem}_{args.axis}_{args.training}.png")
    with atomic_path(figure) as tmp:
        plot_calibration_axis(rows, args.axis, args.training).savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    print(args.results.with_suffix(".md").read_text())

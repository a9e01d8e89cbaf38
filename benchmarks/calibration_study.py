"""When does tactile calibration pay? The references and SafeDiff V / V+T (force intact and ablated) along an axis.

    python benchmarks/calibration_study.py --axis execute --values 1 2 4 8 --training shipped
    python benchmarks/calibration_study.py --axis execute --values 1 8 --training selected --seeds 0 1 2
    python benchmarks/calibration_study.py --axis arm_stiffness --values 3000 5000 8000 --training stiff
    python benchmarks/calibration_study.py --axis grasp_shift_mm --values -40 0 40 --training shipped

``shipped``: the shipped ``quick`` models (checkpoints selected replanning every tick) at every value;
``selected``: V and V+T trained with the ``quick`` recipe per training seed, each checkpoint selected on
rollouts in the regime it is evaluated in (trained here where missing, ~5 min a run on 2 cores);
``dagger``: the ``selected`` models after one DAgger round in the same regime (their own closed loops,
executing as many planned states per plan, relabelled by the oracle; ``studies.dagger``); ``rule``: the
``selected`` models trained as long again on the demonstrations plus episodes the proprioceptive rule
executed in the same chunks, relabelled by the oracle (force that shows a persistent error of the arc,
labels on the true arc); ``push``: V and V+T trained on demonstrations under the calibrated lean on the
tool whose labels compensate each lean once it has begun (for the ``lean_n`` axis); ``push4``: the same
trained 4 epochs, each checkpoint selected on validation rollouts under the lean; ``push4_dagger``: the
``push4`` models after one DAgger round under the lean (their own loops, where the force shows the
pushes they did not answer, relabelled by the oracle compensating each push once begun), selected under
the lean; ``stiff``: V and V+T trained on demonstrations on the arm of each ``arm_stiffness`` point (the
demonstrator following that arm's lead schedule), each checkpoint selected on rollouts on that arm.
Writes ``benchmarks/results/calibration_study.json`` (resumable, one row per evaluation) and ``.md``
(``safediff_core.studies.calibration``), the figure of the axis and training run
(``calibration_study_<axis>_<training>.png``), and the force sensitivity of each V+T model in its regime to
``calibration_study_sensitivity.json`` (``studies.force_use``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from safediff_core.paths import ProjectPaths, eval_dir
from safediff_core.shipping import shipped_run
from safediff_core.studies.calibration import (
    AXES,
    arm_setting,
    calibration_markdown,
    dagger_runs,
    learned_variants,
    push_dataset,
    push_trained_runs,
    reference_variants,
    rule_relabelled_runs,
    run_axis,
    run_sensitivity,
    selected_runs,
    stiffness_trained_runs,
)
from safediff_core.utils.atomic import atomic_path, write_text_atomic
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
    trainings = ("shipped", "selected", "dagger", "rule", "push", "push4", "push4_dagger", "stiff")
    parser.add_argument("--training", default="shipped", choices=trainings, help="how the learned planners are trained")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], help="training seeds (training selected)")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--references", nargs="*", default=["oracle", "admittance", "proprio", "geometric"])
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "calibration_study.json")
    parser.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask scheduler: the evaluations run there")
    args = parser.parse_args()
    if args.training == "stiff" and args.axis != "arm_stiffness":
        parser.error("--training stiff trains on the arm of each point of --axis arm_stiffness")

    sensitivity = args.results.with_name(args.results.stem + "_sensitivity.json")

    def variants_at(value: int) -> list:
        variants = reference_variants(tuple(args.references))
        execute = value if args.axis == "execute" else 1  # the regime the models are selected in
        for seed in args.seeds:
            if args.training == "shipped":
                runs = {m: shipped_run("quick", m) for m in ("safediff_v", "safediff")}
            elif args.training == "push":
                runs = push_trained_runs(paths.artifacts, "quick", seed)
            elif args.training.startswith("push4"):
                runs = push_trained_runs(paths.artifacts, "quick", seed, epochs=4, select_under_push=True)
            elif args.training == "stiff":
                runs = stiffness_trained_runs(paths.artifacts, "quick", seed, arm_setting(value))
            else:
                runs = selected_runs(paths.artifacts, "quick", execute, seed)
            if args.training == "dagger":
                runs = dagger_runs(paths.artifacts, "quick", runs, execute, seed)
            if args.training == "push4_dagger":  # their own loops under the lean, relabelled compensating it
                lean = push_dataset(paths.artifacts, "quick")
                runs = dagger_runs(paths.artifacts, "quick", runs, execute, seed, lean, "tool_lean")
            if args.training == "rule":
                runs = rule_relabelled_runs(paths.artifacts, "quick", runs, execute, seed)
            variants += learned_variants(runs, seed)
            if args.axis == "execute":  # the probe plans calm: its regime is the executed states
                run_sensitivity(sensitivity, runs["safediff"], args.axis, value, args.training, seed)
        return variants

    rows = run_axis(
        args.axis, tuple(args.values), variants_at, args.results, eval_dir(paths.artifacts, "quick"),
        episodes=args.episodes, training=args.training, scheduler=args.scheduler,
    )  # fmt: skip
    measured = json.loads(sensitivity.read_text()) if sensitivity.exists() else []
    markdown = calibration_markdown(rows, sensitivity=measured)  # rows of many calls: no one wall time
    write_text_atomic(args.results.with_suffix(".md"), markdown)
    figure = args.results.with_name(f"{args.results.stem}_{args.axis}_{args.training}.png")
    with atomic_path(figure) as tmp:
        plot_calibration_axis(rows, args.axis, args.training).savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    print(args.results.with_suffix(".md").read_text())

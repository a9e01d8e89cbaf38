"""Train learned methods from several training seeds at a profile and score each on the test scenarios.

    python benchmarks/seed_study.py --runs safediff:0,1,2 safediff_v:0,1,2 --variant cpu

Each run trains on the profile's dataset (``artifacts/<profile>/dataset-*``, generated if missing) and
its selected and last checkpoints are evaluated on 40 ``test_unseen`` scenarios (base seed 0, Table
1's; ``--split`` and ``--episodes`` choose others). Rows accumulate in
``benchmarks/results/seed_study.json`` (a finished run is never redone); ``seed_study.md`` is
rewritten from them (see ``safediff_core.studies.seed_study``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from safediff_core.data.generate import GenerateConfig, default_dataset_dir, generate
from safediff_core.studies.seed_study import StudyRun, run_study, study_markdown

CPU_NET = {"dims": [32, 64, 128]}
VARIANTS = {
    "default": {},
    "paper": {"diffusion": {"prediction_type": "epsilon"}},
    "paper-x0": {"diffusion": {"prediction_type": "sample"}},
    "cpu": {"model": CPU_NET, "diffusion": {"prediction_type": "epsilon"}},
    "cpu-noori": {
        "model": {**CPU_NET, "robot_state_parts": ["position", "twist", "qd"]},
        "diffusion": {"prediction_type": "epsilon"},
    },
    "cpu-x0": {"model": CPU_NET, "diffusion": {"prediction_type": "sample"}},
}
"""Model- and diffusion-config changes by name: ``default`` changes nothing (any method); ``paper``
is the paper's U-Net (dims 32-64-128-256), ``cpu`` a CPU-sized one (dims 32-64-128), both predicting
the noise (the parameterisation the first studies ran with); ``cpu-noori`` reads the robot state
without its orientation and joint positions; the ``-x0`` variants predict the clean plan (the
default since)."""

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="METHOD:SEED[,SEED...]")
    parser.add_argument("--variant", choices=sorted(VARIANTS), default="cpu")
    parser.add_argument("--tag", default="", help="appended to the variant's name (a run folder of its own)")
    parser.add_argument("--epochs", type=int, help="instead of the profile's")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--split", default="test_unseen", help="the test split each run is scored on")
    parser.add_argument("--episodes", type=int, default=40, help="scenarios of --split (base seed 0)")
    parser.add_argument("--artifacts", type=Path, default=Path("artifacts"))
    parser.add_argument("--results", type=Path, default=Path(__file__).parent / "results" / "seed_study.json")
    args = parser.parse_args()
    dataset = default_dataset_dir(args.artifacts, args.profile)
    generate(GenerateConfig(split="train", out=dataset, profile=args.profile, workers=2))
    name = f"{args.variant}-{args.tag}" if args.tag else args.variant
    train = {"epochs": args.epochs} if args.epochs else {}
    runs = [
        StudyRun(
            method,
            int(seed),
            name,
            VARIANTS[args.variant].get("model", {}),
            train,
            VARIANTS[args.variant].get("diffusion", {}),
        )
        for spec in args.runs
        for method, seeds in [spec.split(":")]
        for seed in seeds.split(",")
    ]
    rows = run_study(
        runs,
        args.results,
        dataset,
        args.artifacts / args.profile / "seed_study",
        profile=args.profile,
        split=args.split,
        episodes=args.episodes,
    )
    args.results.with_suffix(".md").write_text(study_markdown(json.loads(args.results.read_text())))

"""What one training of each learned method costs, part by part (optimiser steps, validation loss,
validation rollouts), on the profile's dataset: the cost model behind the ``make reproduce`` budget.

Writes ``benchmarks/results/training_budget.json`` and ``.md`` (see ``safediff_core.perf.training_budget``);
the dataset is generated first if it is missing (about 7 minutes at ``quick`` on 2 cores).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.data.generate import GenerateConfig, default_dataset_dir, generate
from safediff_core.perf.training_budget import write_training_budget

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--artifacts", type=Path, default=Path(__file__).parents[1] / "artifacts")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "training_budget.json")
    args = parser.parse_args()
    data = default_dataset_dir(args.artifacts, args.profile)
    generate(GenerateConfig(split="train", out=data, profile=args.profile))
    write_training_budget(args.out, data, args.profile)
    print(Path(args.out).with_suffix(".md").read_text())

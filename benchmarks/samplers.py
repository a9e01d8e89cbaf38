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
from pathlib import Path

from safediff_core.data.generate import ensure_dataset
from safediff_core.paths import ProjectPaths
from safediff_core.studies.samplers import (
    SAMPLER_VARIANTS,
    SamplerEntry,
    sampler_markdown,
    sampler_record,
    train_variants,
)
from safediff_core.utils.measurement import write_measurement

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
    args = parser.parse_args()
    paths = ProjectPaths.find()
    teacher = args.teacher or paths.root / "pretrained" / "quick" / args.method
    dataset = ensure_dataset(paths.artifacts, "quick", seed=0)
    study = paths.artifacts / "quick" / "sampler_study"
    runs = train_variants(
        args.method, dataset, teacher, study, tuple(args.variants), seed=args.seed, epochs=args.epochs
    )
    entries = [SamplerEntry(f"ddim-{k}", teacher, k) for k in sorted({2, *args.ddim_steps})]
    suffix = f"-{args.epochs}ep" if args.epochs else ""
    for name in ("ddim-small", "flow-small"):
        entries += [SamplerEntry(f"{name}{suffix}-{k}", runs[name], k) for k in (1, 2) if name in runs]
    if "distilled" in runs:
        entries.append(SamplerEntry(f"distilled{suffix}", runs["distilled"]))
    if args.student is not None:
        entries.append(SamplerEntry("student", args.student))
    out = paths.benchmark_results / f"samplers_{args.method}{suffix}.json"

    def measure() -> dict:
        return sampler_record(entries, args.method, "ddim-2", args.episodes, dataset)

    write_measurement(out, measure, sampler_markdown)
    print(out.with_suffix(".md").read_text())

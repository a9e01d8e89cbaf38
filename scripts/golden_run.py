"""The golden run: generate, train one epoch and evaluate a few scenarios at ``smoke``, then print a
SHA-256 for every shard array, weight tensor, trace and metrics file.

A change that is meant to leave behaviour alone (a move of code, a new config field at its default, a
pure speed-up) must print the same digests before and after, on the same machine::

    git stash && python scripts/golden_run.py --out /tmp/before > before.txt && git stash pop
    python scripts/golden_run.py --out /tmp/after > after.txt && diff before.txt after.txt

It drives the command line (``python -m safediff_core``) and reads what it wrote with zarr, safetensors
and pandas directly, so it needs no import path of the package and works across a reorganisation.
Arrays are digested by their decoded values (dtype, shape and bytes), not their file bytes, so a change
of storage format that keeps every value keeps its digest. Across machine types PyBullet's solver
differs in the last bits; compare digests on one machine only.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import zarr
from safetensors.numpy import load_file

SMOKE = ("--profile", "smoke")
DATASETS = (
    ("data", "train", ("--episodes", "8")),
    ("data_lean", "train", ("--episodes", "4", "--disturbance-kind", "tool_lean")),
    ("data_stiff", "train", ("--episodes", "4", "--arm-stiffness", "5000")),
    ("data", "onpolicy", ("--episodes", "4", "--executor-rule", "proprio", "--execute", "4")),
)
"""(folder, split, options) of every generation: the calm training set, demonstrations under the lean and
on a stiffer arm, and relabelled closed-loop episodes of a non-learned executor run 4 states a plan."""
EVALUATIONS = (
    ("oracle", "test_unseen", ("--disturbance", "--disturbance-kind", "target")),
    ("geometric", "test_unseen", ()),
    ("admittance", "test_unseen", ()),
    ("oracle", "test_unseen", ()),
    ("oracle", "test_unseen", ("--disturbance",)),
    ("oracle", "test_unseen", ("--arm-stiffness", "5000")),
    ("geometric", "test_unseen", ("--grasp-shift", "0.02")),
    ("admittance", "test_unseen", ("--disturbance", "--disturbance-size", "15")),
    ("safediff", "test_unseen", ()),
    ("safediff", "test_unseen", ("--disturbance", "--disturbance-kind", "target")),
    ("safediff", "test_unseen", ("--execute", "4")),
    ("student", "test_unseen", ()),
)
"""(method, split, options) of every evaluation: the learned ones plan with the golden run's model
(``safediff``) or the one-pass student distilled from it (``student``). The first disturbed ones are pinned
to the setpoint jump (``target``), the disturbance the golden traces were first recorded with; the
others cover the default disturbance, a non-default size, arm and grasp, and chunked execution."""
VOLATILE_METRICS = ("wall_time_s", "ran_on")
"""Metrics keys that are not results: how long it took, and where it ran (the machine's description,
which gains a field when the provenance learns to say more about the machine)."""
LOCAL_CONFIG = ("checkpoint",)
"""Keys of the recorded evaluation config that name this machine's folders."""


def digest_array(values: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and values; an object array (strings, None) by its values'
    text, since its bytes are pointers."""
    if values.dtype == object:
        return hashlib.sha256(json.dumps([None if v is None else str(v) for v in values]).encode()).hexdigest()
    values = np.ascontiguousarray(values)
    header = f"{values.dtype.str}{values.shape}".encode()
    return hashlib.sha256(header + values.tobytes()).hexdigest()


def shard_digests(split_dir: Path) -> Iterator[tuple[str, str]]:
    for shard in sorted(split_dir.glob("shard_*.zarr")):
        group = zarr.open_group(str(shard), mode="r")
        for name in sorted(group.array_keys()):
            yield f"{split_dir.parent.name}/{split_dir.name}/{shard.name}/{name}", digest_array(group[name][...])


def weight_digests(run_dir: Path) -> Iterator[tuple[str, str]]:
    for file in sorted(run_dir.rglob("*.safetensors")):
        tensors = load_file(str(file))
        for name in sorted(tensors):
            yield f"{file.relative_to(run_dir)}:{name}", digest_array(tensors[name])


def trace_digests(eval_dir: Path) -> Iterator[tuple[str, str]]:
    traces = pd.read_parquet(eval_dir / "traces.parquet")
    for column in traces.columns:
        yield f"{eval_dir.name}/traces:{column}", digest_array(traces[column].to_numpy())
    metrics = json.loads((eval_dir / "metrics.json").read_text())
    kept = {k: v for k, v in metrics.items() if k not in VOLATILE_METRICS}
    kept["config"] = {k: v for k, v in kept.get("config", {}).items() if k not in LOCAL_CONFIG}
    yield f"{eval_dir.name}/metrics", hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()


def cli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "safediff_core", *args], check=True, stdout=subprocess.DEVNULL)


def evaluation_name(method: str, split: str, options: tuple[str, ...]) -> str:
    """The folder of one evaluation: method, split and its options, e.g. ``oracle_test_unseen_disturbance``."""
    words = [w.lstrip("-").replace("-", "_").replace(".", "p") for w in options]
    return "_".join([method, split, *words])


def golden_run(out: Path, episodes: int) -> list[tuple[str, str]]:
    """Run the pipeline into ``out`` (resumable: finished stages are reused) and return its digests."""
    run, student = out / "run", out / "student"
    digests = []
    for folder, split, options in DATASETS:
        data = out / folder
        cli("generate", *SMOKE, "--split", split, *options, "--workers", "1", "--out", str(data))
        digests += shard_digests(data / split)
    data = out / "data"
    if not (run / "best").exists():
        cli("train", "--method", "safediff", *SMOKE, "--data", str(data), "--epochs", "1", "--out", str(run))
    if not (student / "best").exists():
        cli(
            "train", "--method", "safediff", *SMOKE, "--data", str(data), "--epochs", "1",
            "--teacher", str(run / "best"), "--out", str(student),
        )  # fmt: skip
    digests += [*weight_digests(run), *(("student/" + k, v) for k, v in weight_digests(student))]
    for method, split, options in EVALUATIONS:
        target = out / "eval" / evaluation_name(method, split, options)
        if not (target / "metrics.json").exists():
            model = {"safediff": run, "student": student}.get(method)
            extra = ["--checkpoint", str(model / "best")] if model is not None else []
            cli(
                "evaluate", "--method", "safediff" if model is not None else method, "--split", split, *SMOKE,
                "--episodes", str(episodes), "--workers", "1", *options, *extra, "--out", str(target),
            )  # fmt: skip
        digests += trace_digests(target)
    return digests


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="working folder (reused if it exists)")
    parser.add_argument("--episodes", type=int, default=2, help="scenarios per evaluation")
    args = parser.parse_args(argv)
    for name, digest in golden_run(args.out, args.episodes):
        print(f"{digest}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What a Dask cluster costs against the local pool: evaluation throughput and a reduced seed table.

Two measurements, each on this machine (``benchmarks/cluster.py``):

- **Evaluation throughput** (:func:`evaluation_throughput`): one method's ``quick`` evaluation through
  ``workers`` local processes and through a ``LocalCluster`` of as many one-thread worker processes.
  The steady-state rate is the difference of two runs, ``(n_long - n_short) / (t_long - t_short)``,
  so what every run pays once (spawning workers, loading the model, connecting to the scheduler)
  cancels out; the cluster's own start-up is timed apart. Rounds alternate local and cluster (a
  shared machine's speed drifts over minutes), and the two must give identical traces.
- **A reduced seed table** (:func:`seed_table_wall`): the oracle and See-Hear-Feel (the learned
  method that trains fastest) from two training seeds on one split, trained and evaluated from
  nothing (the dataset shared) with one local worker, two, and two ``LocalCluster`` layouts
  (:data:`CLUSTER_LAYOUTS`): one worker process declaring the machine's cores, and two worker
  processes declaring the recipe's threads each, which oversubscribes a machine of that many cores
  whenever two trainings run side by side.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from safediff_core.data.generate import default_dataset_dir, ensure_dataset
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate
from safediff_core.shipping import shipped_run
from safediff_core.studies.seed_table import SeedTableConfig, run_seed_table
from safediff_core.task.profiles import get_profile
from safediff_core.training.recipes import train_config_for_profile
from safediff_core.utils.measurement import write_measurement


@dataclasses.dataclass(frozen=True)
class ClusterLayout:
    """A ``LocalCluster`` of ``workers`` processes, each with ``slots`` task slots (``--nthreads``) and
    declaring ``threads`` units of the training resource (``--resources threads=N``)."""

    workers: int
    slots: int
    threads: int

    def label(self) -> str:
        return (
            f"LocalCluster, {self.workers} worker{'s' if self.workers > 1 else ''} "
            f"x {self.slots} slot{'s' if self.slots > 1 else ''}, threads={self.threads} each"
        )


CLUSTER_LAYOUTS = (ClusterLayout(workers=1, slots=2, threads=2), ClusterLayout(workers=2, slots=1, threads=2))
"""The layouts the reduced seed table runs on (2 cores): ``docs/usage.md``'s (declared threads = cores) and
the issue's two worker processes, each declaring a whole training's threads."""


def _local_cluster(workers: int, resources: dict | None = None, slots: int = 1):
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=workers, threads_per_worker=slots, processes=True, dashboard_address=None, resources=resources
    )


def _timed_evaluate(config: EvalConfig) -> tuple[float, pd.DataFrame]:
    start = time.perf_counter()
    _, traces = evaluate(config, progress=False)
    return time.perf_counter() - start, traces


def evaluation_throughput(
    method: str = "safediff",
    profile: str = "quick",
    short: int = 40,
    long: int = 160,
    workers: int = 2,
    rounds: int = 2,
) -> dict:
    """Steady-state scenarios/s of ``method``'s shipped ``profile`` model on ``test_unseen`` through
    ``workers`` local processes and a ``workers``-process ``LocalCluster``, per round and their median."""
    checkpoint = shipped_run(profile, method)
    if checkpoint is None:
        raise FileNotFoundError(f"no shipped {method} model at profile {profile!r}")
    base = EvalConfig(
        method,
        "test_unseen",
        long,
        workers=workers,
        batch=get_profile(profile).eval_batch,
        checkpoint=str(checkpoint),
    )
    start = time.perf_counter()
    cluster = _local_cluster(workers)
    startup_s = time.perf_counter() - start
    runs: dict[str, list[dict]] = {"local": [], "cluster": []}
    identical = True
    try:
        for _ in range(rounds):
            for where, scheduler in (("local", None), ("cluster", cluster.scheduler_address)):
                t_short, _ = _timed_evaluate(dataclasses.replace(base, episodes=short, scheduler=scheduler))
                t_long, traces = _timed_evaluate(dataclasses.replace(base, scheduler=scheduler))
                runs[where].append(
                    {
                        "short_s": round(t_short, 2),
                        "long_s": round(t_long, 2),
                        "steady_scenarios_per_s": (long - short) / (t_long - t_short),
                    }
                )
                if where == "local":
                    reference = traces
                else:
                    identical = identical and traces.equals(reference)
    finally:
        cluster.close()

    def median(where: str) -> float:
        return float(pd.Series([r["steady_scenarios_per_s"] for r in runs[where]]).median())

    local, dask = median("local"), median("cluster")
    return {
        "method": method,
        "profile": profile,
        "workers": workers,
        "lockstep": base.lockstep,
        "scenarios": [short, long],
        "cluster_startup_s": round(startup_s, 2),
        "rounds": runs,
        "local_scenarios_per_s": local,
        "cluster_scenarios_per_s": dask,
        "cluster_vs_local": dask / local,
        "identical_traces": identical,
    }


def seed_table_wall(
    methods: tuple[str, ...] = ("oracle", "shf"),
    seeds: tuple[int, ...] = (0, 1),
    profile: str = "quick",
    split: str = "test_unseen",
    artifacts_dir: Path = Path("artifacts"),
) -> dict:
    """Wall time of the same reduced seed table trained and evaluated from nothing on one local
    worker, two local workers and each of :data:`CLUSTER_LAYOUTS`. The cluster's rows must equal
    the two local workers' (both plan with one torch thread per task)."""
    config = SeedTableConfig(profile, methods=methods, seeds=seeds, splits=(split,))
    dataset = ensure_dataset(artifacts_dir, profile)
    threads = train_config_for_profile(profile).threads
    scratch = Path(tempfile.mkdtemp(prefix="safediff-cluster-"))
    walls: dict[str, float] = {}
    tables: dict[str, list[dict]] = {}
    try:
        places: list[tuple[str, ClusterLayout | None]] = [("1 local worker", None), ("2 local workers", None)]
        places += [(layout.label(), layout) for layout in CLUSTER_LAYOUTS]
        for i, (where, layout) in enumerate(places):
            root = scratch / f"place{i}"
            shared = default_dataset_dir(root, profile)
            shared.parent.mkdir(parents=True)
            shared.symlink_to(Path(dataset).resolve())  # the same demonstrations, new trainings
            start = time.perf_counter()
            if layout is not None:
                with _local_cluster(layout.workers, {"threads": layout.threads}, layout.slots) as cluster:
                    rows = run_seed_table(
                        config, root, root / "table.json", progress=False, scheduler=cluster.scheduler_address
                    )
            else:
                rows = run_seed_table(config, root, root / "table.json", progress=False, workers=int(where[0]))
            walls[where] = time.perf_counter() - start
            tables[where] = rows
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    measured = {
        where: [{k: r[k] for k in ("key", "SuR", "AHF", "MHF")} for r in rows] for where, rows in tables.items()
    }
    # like with like: one local worker plans with two torch threads (``evaluation_threads``), the pool's
    # and the cluster's workers with one each, so only those two must give the same rows
    reference = measured["2 local workers"]
    return {
        "methods": list(methods),
        "seeds": list(seeds),
        "profile": profile,
        "split": split,
        "episodes": config.scenarios,
        "train_threads": threads,
        "wall_s": {k: round(v, 1) for k, v in walls.items()},
        "rows": reference,
        "rows_agree": {layout.label(): measured[layout.label()] == reference for layout in CLUSTER_LAYOUTS},
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "(unset)"),
    }


def _agreement(rows_agree: dict[str, bool], where: str) -> str:
    if where not in rows_agree:
        return "(reference)" if where == "2 local workers" else "-"
    return "yes" if rows_agree[where] else "NO"


def cluster_markdown(record: dict) -> str:
    """The record as ``docs/usage.md``'s "On a cluster" tables."""
    figures = record["figures"]
    machine = record["machine"]
    lines = [
        f"Measured by `benchmarks/cluster.py` at commit `{record['git_commit'][:12]}` on "
        f"{machine['processor']}, {machine['cpu_count']} cores.",
        "",
    ]
    if "evaluation" in figures:
        e = figures["evaluation"]
        lines += [
            f"Evaluation, `{e['method']}` at `{e['profile']}` on `test_unseen` ({e['workers']} worker processes, "
            f"{e['lockstep']} environments in lockstep each): steady state from runs of {e['scenarios'][0]} and "
            f"{e['scenarios'][1]} scenarios, median of {len(e['rounds']['local'])} alternating rounds.",
            "",
            "| where | scenarios/s (steady) | per round | start-up |",
            "|---|---|---|---|",
            f"| local pool | {e['local_scenarios_per_s']:.2f} | "
            + ", ".join(f"{r['steady_scenarios_per_s']:.2f}" for r in e["rounds"]["local"])
            + " | workers spawned per evaluation (in the difference) |",
            f"| `LocalCluster` | {e['cluster_scenarios_per_s']:.2f} | "
            + ", ".join(f"{r['steady_scenarios_per_s']:.2f}" for r in e["rounds"]["cluster"])
            + f" | cluster {e['cluster_startup_s']:.1f} s once |",
            "",
            f"Cluster / local: {e['cluster_vs_local']:.2f} (target >= 0.85); traces identical: "
            f"{'yes' if e['identical_traces'] else 'NO'}.",
            "",
        ]
    if "seed_table" in figures:
        s = figures["seed_table"]
        lines += [
            f"Reduced seed table: {', '.join(f'`{m}`' for m in s['methods'])} from training seeds "
            f"{', '.join(map(str, s['seeds']))} at `{s['profile']}`, {s['episodes']} scenarios of `{s['split']}`, "
            f"trained ({s['train_threads']} threads each) and evaluated from nothing "
            f"(`OMP_WAIT_POLICY` {s['omp_wait_policy']}).",
            "",
            "| where | wall time (min) | rows equal the 2 local workers' |",
            "|---|---|---|",
            *(
                f"| {where} | {wall / 60:.1f} | {_agreement(s['rows_agree'], where)} |"
                for where, wall in s["wall_s"].items()
            ),
            "",
        ]
    return "\n".join(lines)


PARTS = {"evaluation": evaluation_throughput, "seed_table": seed_table_wall}
"""The measurements ``benchmarks/cluster.py`` runs, each into its own record ``cluster_<part>.json``."""


def main(results: Path, *, parts: Sequence[str] = tuple(PARTS)) -> str:
    """``benchmarks/cluster.py``: each of ``parts`` measured into ``results/cluster_<part>.json`` (one record
    per part, each with the commit and machine it ran on); returns their markdown."""
    texts = []
    for part in parts:
        out = Path(results) / f"cluster_{part}.json"
        write_measurement(out, lambda part=part: {part: PARTS[part]()}, cluster_markdown)
        texts.append(out.with_suffix(".md").read_text())
    return "\n".join(texts)

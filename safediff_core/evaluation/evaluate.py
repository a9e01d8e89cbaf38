"""Run a method on a scenario set and write ``metrics.json`` + ``traces.parquet`` (``docs/usage.md``, "Command line").

Episodes run in worker processes (``spawn`` start method, one BLAS/OpenMP thread each) when
``workers > 1``, or on the workers of a Dask cluster when ``scheduler`` names one
(:mod:`safediff_core.utils.executor`): the same chunks of scenarios either way, so the same metrics
and traces, and ``metrics.json`` says under ``ran_on`` which machines ran them. With ``batch > 1`` a
learned method's worker runs up to that many environments in lockstep and plans them in one model
batch (``policies.rollout.run_episodes_lockstep``). An episode that raises, or whose worker process
dies (on a cluster: every worker Dask retried it on), is reported in ``metrics.json`` under
``errors`` and the rest of the set still finishes; the metrics are then computed over the episodes
that ran, and the count says so. :func:`evaluate_many` runs a table's evaluations on one pool of
workers, each with the results it gets alone.
"""

from __future__ import annotations

import json
import math
import os
import traceback
from collections.abc import Callable, Mapping, Sequence
from contextlib import closing, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import pandas as pd
from tqdm.auto import tqdm

from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.planners import evaluation_threads, make_planner
from safediff_core.policies import Planner, run_episode
from safediff_core.policies.rollout import TRACE_COLUMNS, run_episodes_lockstep
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.task.methods import get_method
from safediff_core.task.metrics import compute_metrics
from safediff_core.task.scenarios import Scenario, scenario_set
from safediff_core.utils.atomic import atomic_path, write_json_atomic
from safediff_core.utils.executor import LocalExecutor, WorkerSetup, executor_for, state_for
from safediff_core.utils.parallel import TaskOutcome
from safediff_core.utils.threads import set_process_threads, torch_threads


def make_env_config(config: EvalConfig) -> EnvConfig:
    """Environment of an evaluation: the split in the run's regime; no camera for the non-learned planners
    (they need no image)."""
    return config.regime.env_config(config.split, render=get_method(config.method).learned)


@dataclass
class EvalWorker:
    """What one worker process evaluates with: ``config.lockstep`` environments and a planner for each
    (replicas of one model), built once and reused for every chunk of scenarios it runs."""

    envs: list[DoorOpeningEnv]
    planners: list[Planner]
    execute: int

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _build_worker(config: EvalConfig) -> EvalWorker:
    planner = make_planner(config)
    size = config.lockstep
    envs = [DoorOpeningEnv(make_env_config(config)) for _ in range(size)]
    return EvalWorker(envs, [planner] + [planner.replica() for _ in range(size - 1)], config.regime.execute)


def _build_pool_worker(config: EvalConfig) -> EvalWorker:
    """A worker process's :class:`EvalWorker`, its torch threads set first (a reference planner never
    loads torch)."""
    if get_method(config.method).learned:
        set_process_threads(evaluation_threads(config))
    return _build_worker(config)


Outcome = tuple[int, pd.DataFrame | None, str | None]
K = TypeVar("K")


def _run_scenario(worker: EvalWorker, scenario: Scenario) -> Outcome:
    try:
        result = run_episode(
            worker.envs[0],
            worker.planners[0],
            seed=scenario.seed,
            door_id=scenario.door_id,
            episode=scenario.index,
            execute=worker.execute,
        )
        return scenario.index, result.trace, None
    except Exception:  # noqa: BLE001 - one broken episode must not lose the set; it is reported
        return scenario.index, None, traceback.format_exc(limit=3)


def _run_chunk(worker: EvalWorker, chunk: tuple[Scenario, ...]) -> list[Outcome]:
    """A chunk of scenarios in lockstep; if anything in it raises, each is rerun alone to name the culprit."""
    if len(chunk) == 1:
        return [_run_scenario(worker, chunk[0])]
    from safediff_core.policies.learned import plan_batch

    size = min(len(chunk), len(worker.envs))
    try:
        results = run_episodes_lockstep(
            worker.envs[:size], worker.planners[:size], chunk, plan_many=plan_batch, execute=worker.execute
        )
        return [(s.index, r.trace, None) for s, r in zip(chunk, results, strict=True)]
    except Exception:  # noqa: BLE001 - isolate the broken episode, keep the others
        return [_run_scenario(worker, scenario) for scenario in chunk]


@dataclass(frozen=True)
class _Job:
    """One evaluation cut into the chunks its workers run (``config.lockstep`` scenarios each)."""

    config: EvalConfig
    scenarios: list[Scenario]
    chunks: list[tuple[Scenario, ...]]

    @classmethod
    def of(cls, config: EvalConfig) -> _Job:
        make_planner(config)  # fail fast, before starting workers
        scenarios = scenario_set(config.split, config.episodes, config.seed)
        size = config.lockstep
        return cls(config, scenarios, [tuple(scenarios[i : i + size]) for i in range(0, len(scenarios), size)])

    def results(self, results: list[Outcome], where: dict) -> tuple[dict, pd.DataFrame]:
        """The metrics and traces of the finished chunks' outcomes (an episode that failed is named
        under ``errors``; the metrics cover the rest)."""
        results = sorted(results, key=lambda item: item[0])
        errors = {index: err for index, _, err in results if err is not None}
        traces = [trace for _, trace, _ in results if trace is not None]
        if not traces:
            raise RuntimeError(f"every episode failed; first error:\n{next(iter(errors.values()))}")
        trace_df = pd.concat(traces, ignore_index=True)
        trace_df.insert(0, "seed", trace_df["episode"].map({s.index: s.seed for s in self.scenarios}))
        config = self.config
        metrics = {"method": config.method, "split": config.split, **compute_metrics(trace_df)}
        metrics["config"] = config.record()
        metrics["ran_on"] = where
        if errors:
            metrics["errors"] = {str(k): v for k, v in errors.items()}
        return metrics, trace_df


def _run_task(_: None, task: tuple[WorkerSetup, tuple[Scenario, ...]]) -> list[Outcome]:
    """One chunk of one evaluation on a pool that several evaluations share: the worker builds (or
    keeps) the environments and planner of the chunk's own evaluation first."""
    setup, chunk = task
    return _run_chunk(state_for(setup), chunk)


def _evaluate_in_process(job: _Job, bar: tqdm) -> tuple[dict, pd.DataFrame]:
    config = job.config
    threads = torch_threads(evaluation_threads(config)) if get_method(config.method).learned else nullcontext()
    results: list[Outcome] = []
    with threads:
        worker = _build_worker(config)
        try:
            for chunk in job.chunks:
                results.extend(_run_chunk(worker, chunk))
                bar.update(len(chunk))
        finally:
            worker.close()
    return job.results(results, LocalExecutor(1).describe())


def _evaluate_pooled(jobs: dict[int, _Job], bar: tqdm, on_result: Callable[[int, tuple], None]) -> None:
    """Every chunk of ``jobs`` on one pool of workers (``workers`` processes, or the cluster's): a
    worker starts once for all of them, and one evaluation's chunks run while another's finish. A
    chunk's episodes are the same whichever worker runs it and whatever ran there before (its
    environments and planner are built for it), so each job's results are those it gets alone.
    ``on_result(i, (metrics, traces))`` as soon as job ``i``'s last chunk is back."""
    config = next(iter(jobs.values())).config
    tasks, owner = [], []
    for i, job in jobs.items():
        setup = WorkerSetup(_build_pool_worker, (job.config,), EvalWorker.close)
        tasks += [(setup, chunk) for chunk in job.chunks]
        owner += [i] * len(job.chunks)
    left = {i: len(job.chunks) for i, job in jobs.items()}
    outcomes: dict[int, list[Outcome]] = {i: [] for i in jobs}
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with closing(executor_for(config.workers, config.scheduler)) as executor:
        where = executor.describe()

        def done(outcome: TaskOutcome) -> None:
            i, chunk = owner[outcome.index], tasks[outcome.index][1]
            if outcome.crashed is None:
                outcomes[i].extend(outcome.result)
            else:
                outcomes[i].extend((scenario.index, None, outcome.crashed) for scenario in chunk)
            bar.update(len(chunk))
            left[i] -= 1
            if not left[i]:
                on_result(i, jobs[i].results(outcomes[i], where))

        executor.map(_run_task, tasks, on_done=done)


def _pool_of(config: EvalConfig) -> tuple[int, str | None] | None:
    """Which pool runs ``config``: its workers or scheduler; ``None`` for the caller's own process."""
    return None if config.workers == 1 and config.scheduler is None else (config.workers, config.scheduler)


def evaluate(config: EvalConfig, progress: bool = True) -> tuple[dict, pd.DataFrame]:
    """Run ``config`` and return (metrics dict, per-step traces)."""
    return _evaluate_jobs([config], progress, f"{config.method}/{config.split}")[0]


def _evaluate_jobs(
    configs: Sequence[EvalConfig],
    progress: bool,
    desc: str,
    on_result: Callable[[int, tuple], None] | None = None,
) -> list[tuple[dict, pd.DataFrame]]:
    """:func:`evaluate` of each of ``configs``; those that share a pool of workers run on one.
    ``on_result(i, (metrics, traces))`` as soon as ``configs[i]`` is done."""
    jobs = [_Job.of(config) for config in configs]
    results: list = [None] * len(jobs)

    def finished(i: int, result: tuple) -> None:
        results[i] = result
        if on_result is not None:
            on_result(i, result)

    bar = tqdm(total=sum(len(job.scenarios) for job in jobs), desc=desc, disable=not progress)
    pools: dict = {}
    for i, job in enumerate(jobs):
        pools.setdefault(_pool_of(job.config), {})[i] = job
    for pool, members in pools.items():
        if pool is None:
            for i, job in members.items():
                finished(i, _evaluate_in_process(job, bar))
        else:
            _evaluate_pooled(members, bar, finished)
    bar.close()
    return results


def _json_safe(value):
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def write_results(out_dir: Path, metrics: dict, traces: pd.DataFrame) -> None:
    """Write ``metrics.json`` and ``traces.parquet`` atomically (temp name, then rename)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with atomic_path(out_dir / "traces.parquet") as tmp:
        traces.to_parquet(tmp, index=False)
    write_json_atomic(out_dir / "metrics.json", _json_safe(metrics))


def _stored_results(config: EvalConfig, out_dir: Path) -> tuple[dict, pd.DataFrame] | None:
    """The results ``out_dir`` holds of exactly ``config``, or ``None`` (another configuration, or traces
    written before a column of :data:`TRACE_COLUMNS` existed)."""
    metrics_path, traces_path = out_dir / "metrics.json", out_dir / "traces.parquet"
    if metrics_path.exists() and traces_path.exists():
        stored = json.loads(metrics_path.read_text())
        if stored.get("config") == json.loads(json.dumps(config.record())):
            traces = pd.read_parquet(traces_path)
            if set(TRACE_COLUMNS) <= set(traces.columns):
                return stored, traces
    return None


def evaluate_once(config: EvalConfig, out_dir: Path, progress: bool = True) -> tuple[dict, pd.DataFrame]:
    """:func:`evaluate` unless ``out_dir`` already holds the results of exactly this ``config``.

    The notebooks share evaluations this way (03's rows are 04's Table 1 rows); a folder holding
    another configuration, or traces written before a column of :data:`TRACE_COLUMNS` existed, is
    re-evaluated and overwritten atomically.
    """
    return evaluate_many({out_dir: (config, out_dir)}, progress)[out_dir]


def evaluate_many(
    jobs: Mapping[K, tuple[EvalConfig, Path]], progress: bool = True, desc: str = "evaluations"
) -> dict[K, tuple[dict, pd.DataFrame]]:
    """:func:`evaluate_once` of every ``key: (config, out_dir)``, the evaluations still to run sharing
    one pool of workers; returns ``key: (metrics, traces)`` in the order of ``jobs``.

    A table's evaluations are many short ones (10-40 scenarios each). Run one after another, each
    spends seconds spawning its workers, importing torch and building its environments before its
    first step, and its last chunk runs beside an idle worker; on one pool the workers start once
    and the next evaluation's chunks fill the gaps. Each result is the one the evaluation gives
    alone, and it is written as soon as its last chunk is back, so an interrupted table keeps what
    it finished.
    """
    jobs = {key: (config, Path(out_dir)) for key, (config, out_dir) in jobs.items()}
    results = {key: _stored_results(config, out_dir) for key, (config, out_dir) in jobs.items()}
    pending = [key for key, result in results.items() if result is None]
    if len(pending) == 1:
        config = jobs[pending[0]][0]
        desc = f"{config.method}/{config.split}"

    def write(i: int, result: tuple[dict, pd.DataFrame]) -> None:
        write_results(jobs[pending[i]][1], *result)
        results[pending[i]] = result

    _evaluate_jobs([jobs[key][0] for key in pending], progress, desc, write)
    return results

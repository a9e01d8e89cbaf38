"""Run a method on a scenario set and write ``metrics.json`` + ``traces.parquet`` (the README's "Command line").

Episodes run in worker processes (``spawn`` start method, one BLAS/OpenMP thread each) when
``workers > 1``, or on the workers of a Dask cluster when ``scheduler`` names one
(:mod:`safediff_core.utils.executor`): the same chunks of scenarios either way, so the same metrics
and traces, and ``metrics.json`` says under ``ran_on`` which machines ran them. With ``batch > 1`` a
learned method's worker runs up to that many environments in lockstep and plans them in one model
batch (``policies.rollout.run_episodes_lockstep``). An episode that raises, or whose worker process
dies (on a cluster: every worker Dask retried it on), is reported in ``metrics.json`` under
``errors`` and the rest of the set still finishes; the metrics are then computed over the episodes
that ran, and the count says so.
"""

from __future__ import annotations

import json
import math
import os
import traceback
from contextlib import closing, nullcontext
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.planners import evaluation_threads, make_planner
from safediff_core.policies import Planner, run_episode
from safediff_core.policies.rollout import TRACE_COLUMNS, run_episodes_lockstep
from safediff_core.sim.disturbance import disturbance_of_kind
from safediff_core.sim.domains import partial_domain
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.task.methods import get_method
from safediff_core.task.metrics import compute_metrics
from safediff_core.task.scenarios import Scenario, scenario_set
from safediff_core.task.splits import get_split
from safediff_core.utils.atomic import atomic_path, write_json_atomic
from safediff_core.utils.executor import LocalExecutor, WorkerSetup, executor_for
from safediff_core.utils.threads import set_process_threads, torch_threads


def make_env_config(config: EvalConfig) -> EnvConfig:
    """Environment of an evaluation: the split's domain and doors, its arm's stiffness and the grasp's
    shift along the handle where set; no camera for the non-learned planners (they need no image)."""
    disturbance = None
    if config.disturbance:
        disturbance = disturbance_of_kind(config.resolved_disturbance_kind, config.disturbance_size)
    render = get_method(config.method).learned
    if config.shifts is not None:
        domain = partial_domain(config.shifts)
        env = domain.env_config(get_split(config.split).doors, render=render, disturbance=disturbance)
    else:
        env = get_split(config.split).env_config(render=render, disturbance=disturbance)
    env = env.with_arm_stiffness(config.arm_stiffness)
    return replace(env, grasp_shift_m=config.grasp_shift_m) if config.grasp_shift_m else env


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
    return EvalWorker(envs, [planner] + [planner.replica() for _ in range(size - 1)], config.execute)


def _build_pool_worker(config: EvalConfig) -> EvalWorker:
    """A worker process's :class:`EvalWorker`, its torch threads set first (a reference planner never
    loads torch)."""
    if get_method(config.method).learned:
        set_process_threads(evaluation_threads(config))
    return _build_worker(config)


Outcome = tuple[int, pd.DataFrame | None, str | None]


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


def evaluate(config: EvalConfig, progress: bool = True) -> tuple[dict, pd.DataFrame]:
    """Run ``config`` and return (metrics dict, per-step traces)."""
    make_planner(config)  # fail fast, before starting workers
    scenarios = scenario_set(config.split, config.episodes, config.seed)
    size = config.lockstep
    chunks = [tuple(scenarios[i : i + size]) for i in range(0, len(scenarios), size)]
    results: list[Outcome] = []
    bar = tqdm(total=len(scenarios), desc=f"{config.method}/{config.split}", disable=not progress)
    if config.workers == 1 and config.scheduler is None:
        threads = torch_threads(evaluation_threads(config)) if get_method(config.method).learned else nullcontext()
        with threads:
            worker = _build_worker(config)
            try:
                for chunk in chunks:
                    results.extend(_run_chunk(worker, chunk))
                    bar.update(len(chunk))
            finally:
                worker.close()
        where = LocalExecutor(1).describe()
    else:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        with closing(executor_for(config.workers, config.scheduler)) as executor:
            outcomes = executor.map(
                _run_chunk,
                chunks,
                WorkerSetup(_build_pool_worker, (config,), EvalWorker.close),
                on_done=lambda outcome: bar.update(len(chunks[outcome.index])),
            )
            where = executor.describe()
        for chunk, outcome in zip(chunks, outcomes, strict=True):
            if outcome.crashed is None:
                results.extend(outcome.result)
            else:
                results.extend((scenario.index, None, outcome.crashed) for scenario in chunk)
    bar.close()
    results.sort(key=lambda item: item[0])
    errors = {index: err for index, _, err in results if err is not None}
    traces = [trace for _, trace, _ in results if trace is not None]
    if not traces:
        raise RuntimeError(f"every episode failed; first error:\n{next(iter(errors.values()))}")
    trace_df = pd.concat(traces, ignore_index=True)
    trace_df.insert(0, "seed", trace_df["episode"].map({s.index: s.seed for s in scenarios}))
    metrics = {"method": config.method, "split": config.split, **compute_metrics(trace_df)}
    metrics["config"] = config.record()
    metrics["ran_on"] = where
    if errors:
        metrics["errors"] = {str(k): v for k, v in errors.items()}
    return metrics, trace_df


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


def evaluate_once(config: EvalConfig, out_dir: Path, progress: bool = True) -> tuple[dict, pd.DataFrame]:
    """:func:`evaluate` unless ``out_dir`` already holds the results of exactly this ``config``.

    The notebooks share evaluations this way (03's rows are 04's Table 1 rows); a folder holding
    another configuration, or traces written before a column of :data:`TRACE_COLUMNS` existed, is
    re-evaluated and overwritten atomically.
    """
    out_dir = Path(out_dir)
    metrics_path, traces_path = out_dir / "metrics.json", out_dir / "traces.parquet"
    if metrics_path.exists() and traces_path.exists():
        stored = json.loads(metrics_path.read_text())
        if stored.get("config") == json.loads(json.dumps(config.record())):
            traces = pd.read_parquet(traces_path)
            if set(TRACE_COLUMNS) <= set(traces.columns):
                return stored, traces
    metrics, traces = evaluate(config, progress=progress)
    write_results(out_dir, metrics, traces)
    return metrics, traces

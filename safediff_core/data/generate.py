"""Generate scenario sets of demonstrations at any scale, resumably, locally or on a Dask cluster.

A split's scenarios (``safediff_core.task.scenarios``) are cut into contiguous work units of
``episodes_per_shard``; each unit becomes one shard, written whole or not at all. Re-running the
same command skips the shards that are complete and redoes the rest, so an interrupted generation
(a killed worker, a lost machine) finishes with exactly the dataset an uninterrupted run writes.
Every shard is produced by a fresh environment from its scenarios' seeds alone, so the result does
not depend on the number of workers or on which worker ran which shard.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from safediff_core.data.index import build_index, read_generation, write_dataset_card
from safediff_core.data.storage import (
    FORMAT_VERSION,
    CorruptShardError,
    DatasetError,
    shard_name,
    verify_shard,
    write_shard,
)
from safediff_core.errors import ConfigError
from safediff_core.paths import dataset_dir
from safediff_core.policies.demonstrators import DEMONSTRATORS, EXECUTOR_RULES, labeller
from safediff_core.policies.planners import ArcFollowerConfig, schedule_for_arm_stiffness
from safediff_core.sim import robot_model
from safediff_core.sim.doors import get_door
from safediff_core.sim.env import EnvConfig
from safediff_core.task.metrics import MetricsConfig, success_rule
from safediff_core.task.profiles import get_profile
from safediff_core.task.regime import Regime
from safediff_core.task.scenarios import Scenario, scenario_set
from safediff_core.task.splits import get_split
from safediff_core.utils.atomic import write_json_atomic
from safediff_core.utils.executor import executor_for
from safediff_core.utils.fingerprint import stable_repr, versioned
from safediff_core.utils.inputs import check_count, check_seed, parse_scheduler, reach_scheduler
from safediff_core.utils.locks import folder_lock
from safediff_core.utils.threads import torch_threads


@dataclass(frozen=True)
class GenerateConfig:
    """One generation run of one split."""

    split: str
    out: Path
    profile: str = "quick"
    episodes: int | None = None
    """Scenarios to generate (default: the profile's size of the split)."""
    seed: int = 0
    """Base seed of the scenario set."""
    workers: int = 1
    scheduler: str | None = None
    """``tcp://HOST:PORT`` of a Dask scheduler; local worker processes when ``None``."""
    episodes_per_shard: int = 16
    horizon: int = 16
    """L: safe states per label."""
    image_size: int = 64
    executor: Path | None = None
    """Run directory (or checkpoint folder) of a trained planner whose plans are executed while the
    oracle labels: the ``onpolicy`` split's relabelled closed-loop data (DAgger)."""
    executor_rule: str | None = None
    """Instead of a trained model, execute a non-learned planner (:data:`EXECUTOR_RULES`) while the
    oracle labels: demonstrations whose executed plans carry the error that planner makes."""
    demonstrator: str = "oracle"
    """Who labels (``policies.demonstrators.DEMONSTRATORS``): ``oracle``, the privileged oracle (compensating a
    push it applies on the tool), or ``reactive``, the oracle plus a relief read off the observation."""
    regime: Regime = field(default_factory=Regime)
    """The conditions the demonstrations run under (:class:`~safediff_core.task.regime.Regime`): under a
    periodic disturbance (e.g. ``tool_lean``) the labels compensate the push the demonstrator applies
    (``policies.privileged.push_compensated``); on another arm the demonstrator plans with that arm's lead
    schedule (``policies.planners.schedule_for_arm_stiffness``); with the grasp shifted it follows the
    shifted handle's true arc; ``execute``: the planned states an executor runs per plan (1 without one)."""

    def __post_init__(self) -> None:
        get_profile(self.profile)
        if get_split(self.split).role == "stress":
            raise ConfigError(f"--split {self.split} is for evaluation only: no demonstration is generated from it")
        executed = self.executor is not None or self.executor_rule is not None
        if (self.split == "onpolicy") != executed or (self.executor is not None and self.executor_rule is not None):
            raise ConfigError(
                "the onpolicy split holds relabelled episodes of one executor: generate it with --executor "
                "RUN_DIR or --executor-rule NAME, and only it"
            )
        if self.executor_rule is not None and self.executor_rule not in EXECUTOR_RULES:
            raise ConfigError(
                f"unknown --executor-rule {self.executor_rule!r}: choose one of {', '.join(EXECUTOR_RULES)}"
            )
        if self.demonstrator not in DEMONSTRATORS:
            raise ConfigError(f"unknown --demonstrator {self.demonstrator!r}: choose one of {', '.join(DEMONSTRATORS)}")
        if not isinstance(self.regime, Regime):
            raise ConfigError(f"GenerateConfig.regime must be a Regime, got {type(self.regime).__name__}")
        self.regime.check_split(self.split)
        if self.regime.execute != 1 and not executed:
            raise ConfigError("--execute sets the executor's planned states per plan: it needs an executor")
        if self.regime.arm_stiffness is not None and executed:
            raise ConfigError("--arm-stiffness sets the demonstrator's arm; relabelled executors run at the paper's")
        for name in ("workers", "episodes_per_shard", "horizon", "image_size"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.episodes is not None:
            check_count(self.episodes, "--episodes")
        check_seed(self.seed)
        if self.scheduler is not None:
            parse_scheduler(self.scheduler)
        if self.split_dir.exists() and not self.split_dir.is_dir():
            raise ConfigError(f"{self.split_dir} is a file, not a split folder: choose another --out")
        if self.executor is not None:
            from safediff_core.models.checkpoint import load_checkpoint

            load_checkpoint(Path(self.executor))  # a missing or damaged model: one line now, not in a worker

    @property
    def n_episodes(self) -> int:
        return self.episodes if self.episodes is not None else get_split(self.split).size(get_profile(self.profile))

    @property
    def split_dir(self) -> Path:
        return Path(self.out) / self.split

    def env_config(self) -> EnvConfig:
        """The split's domain (main simulator or real-proxy) with its doors, at ``image_size``, in the
        generation's regime."""
        return self.regime.env_config(self.split, image_size=self.image_size)

    def expert(self) -> ArcFollowerConfig:
        """The demonstrator's schedule: ``horizon`` planned states, the lead schedule of the arm."""
        return schedule_for_arm_stiffness(ArcFollowerConfig(horizon=self.horizon), self.regime.arm_stiffness)

    def fingerprint(self, executor_digest: str | None = None) -> str:
        """What makes two shards interchangeable: format, environment (the regime's world among it), the
        demonstrator's settings, label horizon, seeds, sharding, the executor with its planned states
        per plan, the labeller and what the images are (``sim.robot_model.FRAMES_VERSION``); a field
        added at its default leaves the digest unchanged (``utils.fingerprint``).
        ``executor_digest``: the executor's :func:`checkpoint_digest`, where the caller has read it once."""
        parts = (FORMAT_VERSION, self.env_config(), self.expert(), self.split, self.seed, self.episodes_per_shard)
        if self.executor is not None:
            parts += (executor_digest or checkpoint_digest(self.executor),)
        if self.executor_rule is not None:
            parts += (("executor_rule", self.executor_rule),)
        if self.regime.execute != 1:  # only when set, so the fingerprints of earlier datasets stand
            parts += (("execute", self.regime.execute),)
        if self.demonstrator != "oracle":  # the labeller and its law
            parts += (("demonstrator", self.demonstrator, DEMONSTRATORS[self.demonstrator]),)
        if robot_model.FRAMES_VERSION > 1:  # the images: datasets of earlier frames are never reused
            parts += (("frames", robot_model.FRAMES_VERSION),)
        return hashlib.sha1(stable_repr(versioned(parts)).encode()).hexdigest()[:16]


def checkpoint_digest(run_dir: Path) -> str:
    """Digest of a checkpoint's weights and config: on-policy data belong to exactly one model."""
    from safediff_core.models.checkpoint import resolve_checkpoint_dir

    folder = resolve_checkpoint_dir(Path(run_dir))
    digest = hashlib.sha1()
    for name in ("config.json", "model.safetensors"):
        digest.update((folder / name).read_bytes())
    return digest.hexdigest()[:16]


@dataclass(frozen=True)
class ShardTask:
    index: int
    scenarios: tuple[Scenario, ...]
    path: str
    fingerprint: str
    env_config: EnvConfig
    expert: ArcFollowerConfig
    executor: str | None = None
    executor_rule: str | None = None
    execute: int = 1
    demonstrator: str = "oracle"
    arm_stiffness: float | None = None
    """The regime's arm, whose nominal stiffness a relief law divides by."""


@dataclass
class GenerateReport:
    split: str
    episodes: int
    shards: int
    generated_shards: int
    skipped_shards: int
    generated_episodes: int
    seconds: float


def _episode_record(scenario: Scenario, demo, shard: int) -> dict:
    """The index row of one demonstration. ``success`` uses the paper's definition (door past 30 deg,
    peak harmful force under 20 N): the perturbations make most demonstrations *unsafe* on purpose."""
    params = demo.params
    success = MetricsConfig()
    record = {
        "index": scenario.index,
        "seed": scenario.seed,
        "split": scenario.split,
        "seen": get_door(scenario.door_id).seen,
        "shard": shard,
        "steps": demo.length,
        "final_angle_deg": float(demo.meta["final_angle_deg"]),
        "radius": float(demo.meta["radius"]),
        "opened": bool(demo.meta["final_angle_deg"] > success.success_angle_deg),
        "success": success_rule(demo.meta["final_angle_deg"], float(demo.harmful.max()), bool(demo.failure), success),
        "failure": demo.failure or "",
        "peak_harmful": float(demo.harmful.max()),
        "mean_harmful": float(demo.harmful.mean()),
        "peak_effective": float(np.abs(demo.effective).max()),
        **params.as_flat_dict(),
        "params": json.loads(json.dumps(dataclasses.asdict(params))),
    }
    return record


def run_shard(task: ShardTask) -> tuple[int, int]:
    """Generate and write one shard; returns (shard index, episodes). Runs in a worker, planning an
    executor's states on one torch thread (the workers share the cores)."""
    if task.executor is None:  # the demonstrator alone never loads torch
        return _run_shard(task)
    with torch_threads(1):
        return _run_shard(task)


def _run_shard(task: ShardTask) -> tuple[int, int]:
    from safediff_core.data.demonstrator import record_demonstration
    from safediff_core.sim.env import DoorOpeningEnv

    demonstrator = labeller(task.demonstrator, task.expert, task.arm_stiffness)
    executor = None
    if task.executor is not None:
        from safediff_core.policies.learned import LearnedPlanner

        executor = LearnedPlanner.from_checkpoint(Path(task.executor))
    elif task.executor_rule is not None:
        executor = EXECUTOR_RULES[task.executor_rule]()
    env = DoorOpeningEnv(task.env_config)
    try:
        demos, records = [], []
        for scenario in task.scenarios:
            demo = record_demonstration(
                env,
                seed=scenario.seed,
                door_id=scenario.door_id,
                expert=task.expert,
                executor=executor,
                execute=task.execute,
                demonstrator=demonstrator,
            )
            demos.append(demo)
            records.append(_episode_record(scenario, demo, task.index))
    finally:
        env.close()
    write_shard(Path(task.path), demos, records, task.fingerprint)
    return task.index, len(demos)


def _plan(config: GenerateConfig) -> list[ShardTask]:
    scenarios = scenario_set(config.split, config.n_episodes, config.seed)
    per = config.episodes_per_shard
    env_config = config.env_config()
    fingerprint = config.fingerprint()  # the executor's weights read once, not once a shard
    return [
        ShardTask(
            index=i,
            scenarios=tuple(scenarios[start : start + per]),
            path=str(config.split_dir / shard_name(i)),
            fingerprint=fingerprint,
            env_config=env_config,
            expert=config.expert(),
            executor=str(config.executor) if config.executor is not None else None,
            executor_rule=config.executor_rule,
            execute=config.regime.execute,
            demonstrator=config.demonstrator,
            arm_stiffness=config.regime.arm_stiffness,
        )
        for i, start in enumerate(range(0, len(scenarios), per))
    ]


def _pending(config: GenerateConfig, tasks: list[ShardTask]) -> list[ShardTask]:
    """Tasks whose shard is missing or corrupt (a corrupt one is deleted, to be generated again); complete
    shards are checked, leftovers of a crash removed."""
    for leftover in config.split_dir.glob(".shard_*.tmp-*"):
        shutil.rmtree(leftover, ignore_errors=True)
    pending = []
    for task in tasks:
        path = Path(task.path)
        if not path.exists():
            pending.append(task)
            continue
        try:
            shard = verify_shard(path, config.fingerprint())  # every array against its checksum
        except CorruptShardError as err:
            tqdm.write(f"{err}: generating it again")
            shutil.rmtree(path)
            pending.append(task)
            continue
        if [r["index"] for r in shard["episodes"]] != [s.index for s in task.scenarios]:
            raise DatasetError(f"shard {path} holds other episodes than this run plans: generate into another folder")
    return pending


def _shard_task(_state: None, task: ShardTask) -> tuple[int, int]:
    return run_shard(task)


def _run_shards(tasks: list[ShardTask], config: GenerateConfig, bar: tqdm) -> None:
    """Every pending shard, in this process (one worker), local worker processes or on the cluster;
    a shard whose worker died is named once the others are written (the next run generates it)."""
    if config.scheduler is None and config.workers == 1:
        for task in tasks:
            bar.update(run_shard(task)[1])
        return
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with contextlib.closing(executor_for(config.workers, config.scheduler)) as executor:
        outcomes = executor.map(
            _shard_task, tasks, on_done=lambda o: bar.update(o.result[1] if o.crashed is None else 0)
        )
    lost = [tasks[o.index].path for o in outcomes if o.crashed is not None]
    if lost:
        raise DatasetError(f"the workers generating {', '.join(map(str, lost))} died; run the command again to finish")


def generate(config: GenerateConfig, progress: bool = True) -> GenerateReport:
    """Generate (or finish generating) ``config.split`` under ``config.out``, holding the split folder's
    lock (:func:`~safediff_core.utils.locks.folder_lock`); ``generation.json`` and the dataset card are
    written only once the split is complete."""
    start = time.perf_counter()
    if config.scheduler is not None:
        reach_scheduler(config.scheduler)  # one line within seconds if nothing answers, before any work
    new_folder = not config.split_dir.exists()
    try:
        tasks, pending = _generate_locked(config, progress)
    except BaseException:
        if new_folder:  # a run that failed before writing a shard leaves no empty split behind
            _remove_if_empty(config.split_dir)
        raise
    return GenerateReport(
        config.split,
        config.n_episodes,
        len(tasks),
        len(pending),
        len(tasks) - len(pending),
        sum(len(t.scenarios) for t in pending),
        time.perf_counter() - start,
    )


def _remove_if_empty(folder: Path) -> None:
    with contextlib.suppress(OSError):
        folder.rmdir()


def _generate_locked(config: GenerateConfig, progress: bool) -> tuple[list[ShardTask], list[ShardTask]]:
    with folder_lock(config.split_dir, f"generate {config.split}"):
        tasks = _plan(config)
        pending = _pending(config, tasks)
        done_episodes = sum(len(t.scenarios) for t in tasks) - sum(len(t.scenarios) for t in pending)
        bar = tqdm(
            total=config.n_episodes,
            initial=done_episodes,
            desc=f"generate {config.split}",
            unit="ep",
            disable=not progress,
        )
        _run_shards(pending, config, bar)
        bar.close()
        index = build_index(config.split_dir, config.fingerprint())
        if len(index) != config.n_episodes:
            raise DatasetError(f"{config.split_dir} holds {len(index)} episodes, expected {config.n_episodes}")
        write_json_atomic(config.split_dir / "generation.json", _generation_record(config))
        write_dataset_card(Path(config.out))
    return tasks, pending


def _generation_record(config: GenerateConfig) -> dict:
    """What ``generation.json`` says of a completed split."""
    return (
        {
            "split": config.split,
            "profile": config.profile,
            "episodes": config.n_episodes,
            "seed": config.seed,
            "episodes_per_shard": config.episodes_per_shard,
            "horizon": config.horizon,
            "image_size": config.image_size,
            "executor": str(config.executor) if config.executor is not None else None,
            "fingerprint": config.fingerprint(),
            "format_version": FORMAT_VERSION,
            "command": generate_command(config),
        }
        | config.regime.record()
        | ({"executor_rule": config.executor_rule} if config.executor_rule is not None else {})
        | ({"demonstrator": config.demonstrator} if config.demonstrator != "oracle" else {})
    )


def default_dataset_dir(artifacts_dir: Path, profile: str, seed: int = 0, split: str = "train") -> Path:
    """Where the notebooks keep a profile's dataset: ``artifacts/<profile>/dataset-<fingerprint>`` for the
    main simulator's ``train`` split, ``dataset-<split>-<fingerprint>`` for another (``proxy_train``).

    The folder name carries the configuration's fingerprint, so a dataset generated by an older
    version of safediff is never mixed with (or refused in the middle of) a new one.
    """
    fingerprint = GenerateConfig(split=split, out=Path("."), profile=profile, seed=seed).fingerprint()
    name = f"dataset-{fingerprint[:8]}" if split == "train" else f"dataset-{split}-{fingerprint[:8]}"
    return dataset_dir(artifacts_dir, profile, name)


PREVIEW_EPISODES = 48
"""A dataset's first three shards (of 16 episodes): what a notebook shows when it need not train.
A whole number of shards, so a later generation of the whole split keeps them and adds the rest."""


def fingerprinted_config(artifacts_dir: Path, profile: str, prefix: str, **fields) -> GenerateConfig:
    """A generation of ``profile`` with ``fields`` into ``artifacts/<profile>/<prefix>-<fingerprint>``
    (the folder named by what shapes its data, so another configuration never reuses it), on the
    profile's workers."""
    from safediff_core.paths import dataset_dir

    probe = GenerateConfig(out=Path("."), profile=profile, **fields)
    out = dataset_dir(artifacts_dir, profile, f"{prefix}-{probe.fingerprint()[:8]}")
    return dataclasses.replace(probe, out=out, workers=get_profile(profile).workers)


def ensure_dataset(
    artifacts_dir: Path, profile: str, seed: int = 0, episodes: int | None = None, progress: bool = True
) -> Path:
    """The notebooks' training dataset (:func:`default_dataset_dir`), generated unless it is there;
    ``episodes``: only its first that many (a whole number of shards), else the profile's size."""
    out = default_dataset_dir(artifacts_dir, profile, seed)
    config = GenerateConfig(split="train", out=out, profile=profile, seed=seed)
    if episodes is not None:
        if episodes % config.episodes_per_shard:
            raise ConfigError(
                f"a preview holds whole shards: {episodes} is not a multiple of {config.episodes_per_shard}"
            )
        if episodes < config.n_episodes:
            config = dataclasses.replace(config, episodes=episodes)
    if read_generation(config.split_dir).get("episodes", 0) > config.n_episodes:
        return out  # a preview of a split that is already whole
    generate(config, progress=progress)
    return out


def generate_command(config: GenerateConfig) -> str:
    """The CLI command that reproduces ``config`` (recorded in the dataset card)."""
    command = f"python -m safediff_core generate --profile {config.profile} --split {config.split} --out {config.out}"
    if config.episodes is not None:
        command += f" --episodes {config.episodes}"
    if config.seed:
        command += f" --seed {config.seed}"
    if config.episodes_per_shard != GenerateConfig.episodes_per_shard:
        command += f" --episodes-per-shard {config.episodes_per_shard}"
    if config.executor is not None:
        command += f" --executor {config.executor}"
    if config.executor_rule is not None:
        command += f" --executor-rule {config.executor_rule}"
    if config.demonstrator != "oracle":
        command += f" --demonstrator {config.demonstrator}"
    return command + "".join(f" {option}" for option in config.regime.options())

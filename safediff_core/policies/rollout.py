"""The receding-horizon loop: plan L states, execute the first, replan at the policy rate."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from safediff_core.policies.planners import Planner, PlannerContext
from safediff_core.sim.env import DoorOpeningEnv
from safediff_core.sim.randomization import EpisodeParams
from safediff_core.task.metrics import MetricsConfig, episode_success
from safediff_core.task.scenarios import Scenario

TRACE_COLUMNS = (
    "episode",
    "step",
    "t",
    "door_angle_deg",
    "harmful_force",
    "effective_force",
    "force_x",
    "force_y",
    "force_z",
    "disturbed",
    "success",
)
"""The ``traces.parquet`` contract (``docs/usage.md``, "Command line"): one row per executed planned state."""


@dataclass
class EpisodeResult:
    """What one closed-loop episode produced; plain data, the caller plots or saves it."""

    params: EpisodeParams
    trace: pd.DataFrame
    """One row per executed planned state (see :data:`TRACE_COLUMNS`, plus extras: ``measured_*`` is the
    force the planner was shown after the step, which differs from ``force_*`` under a sensor model)."""
    failure: str | None
    plans: list[np.ndarray] = field(default_factory=list)
    """Every (L, 7) plan, when ``record_plans`` was set."""
    frames: list[np.ndarray] = field(default_factory=list)
    """Camera images at each tick, when ``record_frames`` was set."""


def run_episode(
    env: DoorOpeningEnv,
    planner: Planner,
    *,
    seed: int,
    door_id: int | None = None,
    params: EpisodeParams | None = None,
    episode: int = 0,
    execute: int = 1,
    record_plans: bool = False,
    record_frames: bool = False,
    metrics_config: MetricsConfig | None = None,
) -> EpisodeResult:
    """Run one episode of ``planner`` in ``env`` and return its per-tick trace.

    ``seed`` fixes everything random: the episode's draws (through ``env.reset``) and the planner's
    own randomness (a separate stream derived from the same seed). ``execute`` planned states are
    handed to the controller before replanning (1 = replan every tick, the paper's setting).
    The ``success`` column (repeated on every row) follows :func:`safediff_core.task.metrics.episode_success`.
    """
    recorder = EpisodeRecorder(
        env,
        planner,
        seed=seed,
        door_id=door_id,
        params=params,
        episode=episode,
        record_plans=record_plans,
        record_frames=record_frames,
    )
    while not recorder.done:
        recorder.execute(planner.plan(recorder.obs), execute)
    return recorder.result(metrics_config)


def plan_each(planners: Sequence[Planner], observations: Sequence[dict]) -> list[np.ndarray]:
    """Plan for several episodes one at a time (what planners without batched inference do)."""
    return [planner.plan(obs) for planner, obs in zip(planners, observations, strict=True)]


def run_episodes_lockstep(
    envs: Sequence[DoorOpeningEnv],
    planners: Sequence[Planner],
    scenarios: Sequence[Scenario],
    plan_many: Callable[[Sequence[Planner], Sequence[dict]], list[np.ndarray]] = plan_each,
    execute: int = 1,
    metrics_config: MetricsConfig | None = None,
) -> list[EpisodeResult]:
    """Run ``scenarios`` on ``len(envs)`` environments in lockstep, planning for all of them at once.

    Slot ``i`` owns ``envs[i]`` and ``planners[i]``; when its episode ends it starts the next
    scenario, so the batch stays full. ``plan_many`` plans every running episode in one call
    (:func:`safediff_core.policies.learned.plan_batch` stacks them into one model batch). Each
    episode is the one :func:`run_episode` runs (same seeds, same planner resets); a batched model
    only rounds differently in the last bits. Results come back in the order of ``scenarios``.
    """
    if len(envs) != len(planners) or not envs:
        raise ValueError(f"need one planner per environment, got {len(envs)} environments, {len(planners)} planners")
    queue = deque(scenarios)
    running: dict[int, tuple[Scenario, EpisodeRecorder]] = {}
    results: dict[int, EpisodeResult] = {}

    def start(slot: int) -> None:
        if queue:
            scenario = queue.popleft()
            recorder = EpisodeRecorder(
                envs[slot], planners[slot], seed=scenario.seed, door_id=scenario.door_id, episode=scenario.index
            )
            running[slot] = (scenario, recorder)

    for slot in range(len(envs)):
        start(slot)
    while running:
        slots = sorted(running)
        plans = plan_many([planners[s] for s in slots], [running[s][1].obs for s in slots])
        for slot, plan in zip(slots, plans, strict=True):
            scenario, recorder = running[slot]
            recorder.execute(plan, execute)
            if recorder.done:
                results[scenario.index] = recorder.result(metrics_config)
                del running[slot]
                start(slot)
    return [results[s.index] for s in scenarios]


class EpisodeRecorder:
    """One episode in progress: resets the environment and the planner, executes plans, records rows."""

    def __init__(
        self,
        env: DoorOpeningEnv,
        planner: Planner,
        *,
        seed: int,
        door_id: int | None = None,
        params: EpisodeParams | None = None,
        episode: int = 0,
        record_plans: bool = False,
        record_frames: bool = False,
    ) -> None:
        options: dict = {}
        if params is not None:
            options["params"] = params
        elif door_id is not None:
            options["door_id"] = door_id
        self.env = env
        self.episode = episode
        self.obs, self.info = env.reset(seed=seed, options=options)
        planner_rng = np.random.default_rng([seed, 0x5AFED1FF])
        planner.reset(PlannerContext.of(env, planner_rng))
        self.rows: list[dict] = []
        self.plans: list[np.ndarray] = []
        self.frames: list[np.ndarray] = []
        self.record_plans, self.record_frames = record_plans, record_frames
        self.done = False

    def execute(self, plan: np.ndarray, execute: int = 1) -> None:
        """Hand the first ``execute`` states of ``plan`` to the controller, one tick each."""
        if execute < 1:
            raise ValueError(f"execute must be >= 1, got {execute}")
        plan = np.asarray(plan, dtype=float)
        if plan.ndim != 2 or plan.shape[1] != 7:
            raise ValueError(f"planner returned shape {plan.shape}, expected (L, 7)")
        if self.record_plans:
            self.plans.append(plan.copy())
        env = self.env
        for state in plan[:execute]:
            self.obs, _, terminated, truncated, info = env.step(state)
            self.info = info
            if self.record_frames and "image" in self.obs:
                self.frames.append(self.obs["image"])
            force, measured = info["force"], self.obs["force"]
            self.rows.append(
                {
                    "episode": self.episode,
                    "step": info["tick"] - 1,
                    "t": info["time"],
                    "door_angle_deg": info["door_angle_deg"],
                    "harmful_force": info["harmful_force"],
                    "effective_force": info["effective_force"],
                    "force_x": force[0],
                    "force_y": force[1],
                    "force_z": force[2],
                    "measured_x": float(measured[0]),
                    "measured_y": float(measured[1]),
                    "measured_z": float(measured[2]),
                    "harmful_force_peak": info["harmful_force_peak"],
                    "disturbed": info["disturbed"],
                    "peak_exempt": info["peak_exempt"],
                    "door_id": env.params.door_id,
                }
            )
            self.done = terminated or truncated
            if self.done:
                break

    def result(self, metrics_config: MetricsConfig | None = None) -> EpisodeResult:
        trace = pd.DataFrame(self.rows)
        failure = self.info["failure"]
        trace["failure"] = failure or ""
        trace["success"] = episode_success(trace, metrics_config or MetricsConfig(), failure=failure)
        return EpisodeResult(params=self.env.params, trace=trace, failure=failure, plans=self.plans, frames=self.frames)

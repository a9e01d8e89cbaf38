"""The receding-horizon loop: plan L states, execute the first, replan at the policy rate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from safediff_core.env import DoorOpeningEnv
from safediff_core.metrics import MetricsConfig, episode_success
from safediff_core.policies.planners import Planner, PlannerContext
from safediff_core.randomization import EpisodeParams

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
    "success",
)
"""The ``traces.parquet`` contract (DESIGN.md): one row per executed planned state."""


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
    The ``success`` column (repeated on every row) follows :func:`safediff_core.metrics.episode_success`.
    """
    if execute < 1:
        raise ValueError(f"execute must be >= 1, got {execute}")
    options: dict = {}
    if params is not None:
        options["params"] = params
    elif door_id is not None:
        options["door_id"] = door_id
    obs, info = env.reset(seed=seed, options=options)
    planner_rng = np.random.default_rng([seed, 0x5AFED1FF])
    planner.reset(PlannerContext(arc=env.arc, goal_angle=env.config.goal_angle, rng=planner_rng))
    rows: list[dict] = []
    plans: list[np.ndarray] = []
    frames: list[np.ndarray] = []
    done = False
    while not done:
        plan = np.asarray(planner.plan(obs), dtype=float)
        if plan.ndim != 2 or plan.shape[1] != 7:
            raise ValueError(f"planner returned shape {plan.shape}, expected (L, 7)")
        if record_plans:
            plans.append(plan.copy())
        for state in plan[:execute]:
            obs, _, terminated, truncated, info = env.step(state)
            if record_frames and "image" in obs:
                frames.append(obs["image"])
            force, measured = info["force"], obs["force"]
            rows.append(
                {
                    "episode": episode,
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
                    "door_id": env.params.door_id,
                }
            )
            done = terminated or truncated
            if done:
                break
    trace = pd.DataFrame(rows)
    trace["failure"] = info["failure"] or ""
    trace["success"] = episode_success(trace, metrics_config or MetricsConfig(), failure=info["failure"])
    return EpisodeResult(params=env.params, trace=trace, failure=info["failure"], plans=plans, frames=frames)

"""Where a learned evaluation scenario's time goes: physics, the step's PyBullet calls and Python, the
camera, the observation, planning, the episode's bookkeeping, and the pool of worker processes.

One learned planner (a shipped ``quick`` model) runs ``scenarios`` calm ``test_unseen`` scenarios in this
process, one episode at a time on one torch thread (as each evaluation worker plans), with every part
timed where it happens: ``env.reset``, ``env.render`` (the frame), ``env._get_obs`` without the frame
(the observation), ``env.step`` without its observation (the 500 Hz loop), ``planner.plan`` (planning)
and the rest of :func:`~safediff_core.policies.rollout.run_episode` (recording the trace). The 500 Hz
loop is split with :func:`~safediff_core.perf.bench.measure_steps`' per-substep figures of the same
run: ``stepSimulation`` alone, the loop's other PyBullet calls alone, and the Python around them.

Then the scenarios go through ``evaluate`` with the profile's worker processes and batched planning, as
every table runs them, twice: ``scenarios`` and three times as many. The difference of the two wall times
per added scenario is the pool's steady rate, and what the shorter run took beyond it is the pool's
start-up (spawning, imports, loading the model), paid once per evaluation.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable

from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate, make_env_config
from safediff_core.perf.bench import measure_steps
from safediff_core.policies.learned import LearnedPlanner
from safediff_core.policies.rollout import run_episode
from safediff_core.shipping import shipped_run
from safediff_core.sim.env import DoorOpeningEnv
from safediff_core.task.profiles import get_profile
from safediff_core.task.scenarios import scenario_set
from safediff_core.utils.threads import torch_threads

PARTS = (
    "episode reset", "physics", "step PyBullet calls", "step Python", "camera frame", "observation", "planning",
    "recording",
)  # fmt: skip
"""The in-process parts, in the order a tick spends them."""


class PartClock:
    """Seconds spent per named part, by wrapping the callables that do each part's work."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, part: str, fn: Callable, inside: tuple[str, ...] = ()) -> Callable:
        """``fn`` timed as ``part``, less the time spent meanwhile in the ``inside`` parts (a step's
        observation, an observation's frame), which are timed by their own wrappers."""

        def timed(*args, **kwargs):
            before = sum(self.seconds[name] for name in inside)
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                nested = sum(self.seconds[name] for name in inside) - before
                self.seconds[part] += time.perf_counter() - start - nested

        return timed


def scenario_profile(method: str = "safediff", scenarios: int = 20, seed: int = 0, profile: str = "quick") -> dict:
    """The time of one learned scenario, part by part (s per scenario), in process and through the pool."""
    run = shipped_run(profile, method)
    if run is None:
        raise ConfigError(f"no shipped {profile} model of {method!r} to profile")
    config = EvalConfig(method, "test_unseen", scenarios, seed=seed, checkpoint=str(run / "best"))
    steps = measure_steps()
    env = DoorOpeningEnv(make_env_config(config))
    planner = LearnedPlanner.from_checkpoint(run / "best", method=method)
    clock = PartClock()
    env.render = clock.wrap("camera frame", env.render)
    env._get_obs = clock.wrap("observation", env._get_obs, inside=("camera frame",))
    env.step = clock.wrap("step", env.step, inside=("observation", "camera frame"))
    env.reset = clock.wrap("episode reset", env.reset, inside=("observation", "camera frame"))
    planner.plan = clock.wrap("planning", planner.plan)
    ticks = 0
    start = time.perf_counter()
    try:
        with torch_threads(1):  # as each evaluation worker plans
            for s in scenario_set("test_unseen", scenarios, seed):
                ticks += len(run_episode(env, planner, seed=s.seed, door_id=s.door_id, episode=s.index).trace)
    finally:
        env.close()
    in_process = time.perf_counter() - start
    substeps = ticks * env.config.substeps
    loop = clock.seconds.pop("step")
    physics = substeps * steps["physics_step_us"] * 1e-6
    calls = substeps * steps["env_step_api_us"] * 1e-6
    parts = {
        "physics": physics,
        "step PyBullet calls": calls,
        "step Python": loop - physics - calls,
        **clock.seconds,
    }
    parts["recording"] = in_process - sum(parts.values())
    workers = get_profile(profile).workers
    walls = []
    for n in (scenarios, 3 * scenarios):
        pooled = EvalConfig(
            method, "test_unseen", n, seed=seed, checkpoint=str(run / "best"), workers=workers,
            batch=get_profile(profile).eval_batch,
        )  # fmt: skip
        start = time.perf_counter()
        evaluate(pooled, progress=False)
        walls.append(time.perf_counter() - start)
    steady = (walls[1] - walls[0]) / (2 * scenarios)
    if steady <= 0:
        raise ConfigError(f"the pool's two runs ({walls[0]:.1f} s, {walls[1]:.1f} s) resolve no rate: more --scenarios")
    return {
        "method": method,
        "model": str(run.name),
        "scenarios": scenarios,
        "ticks_per_scenario": ticks / scenarios,
        "seconds_per_scenario": {part: parts[part] / scenarios for part in PARTS},
        "in_process_s_per_scenario": in_process / scenarios,
        "pool_workers": workers,
        "pool_s_per_scenario": steady,
        "pool_startup_s": walls[0] - scenarios * steady,
        "steps": steps,
    }


def scenario_profile_markdown(record: dict) -> str:
    """The profile as a table: each part's seconds per scenario and share of the in-process time."""
    f = record["figures"]
    total = f["in_process_s_per_scenario"]
    lines = [
        f"# Where a learned scenario's time goes ({f['method']}, shipped `{f['model']}`, {f['scenarios']} calm "
        f"`test_unseen` scenarios, {f['ticks_per_scenario']:.0f} ticks each)",
        "",
        f"Commit `{record['git_commit'][:12]}`, {record['machine'].get('cpu') or record['machine']['processor']}; "
        "`python benchmarks/scenario_profile.py` (`safediff_core.perf.scenario_profile`).",
        "",
        "| part | s per scenario | share |",
        "|---|---|---|",
    ]
    for part, seconds in f["seconds_per_scenario"].items():
        lines.append(f"| {part} | {seconds:.4f} | {100 * seconds / total:.0f} % |")
    lines += [
        f"| **in process, one episode at a time** | **{total:.4f}** | 100 % |",
        "",
        f"Through `evaluate` with {f['pool_workers']} worker processes and batched planning, as the tables run: "
        f"{f['pool_s_per_scenario']:.4f} s of wall time per added scenario ({1 / f['pool_s_per_scenario']:.2f} "
        f"scenarios/s), after {f['pool_startup_s']:.1f} s of start-up per evaluation.",
        "",
        f"The 500 Hz loop's split, per substep: `stepSimulation` {f['steps']['physics_step_us']:.1f} µs, the "
        f"other PyBullet calls {f['steps']['env_step_api_us']:.1f} µs, the whole step "
        f"{f['steps']['env_step_us']:.1f} µs ({f['steps']['env_overhead_ratio']:.2f}x the bare physics step).",
    ]
    return "\n".join(lines) + "\n"

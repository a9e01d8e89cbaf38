"""The bench's "other PyBullet calls" of a 500 Hz step are exactly the calls ``DoorOpeningEnv.step``
makes per substep, so the bench's bound cannot go stale when the step changes."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pybullet

from safediff_core.perf.bench import BENCH_DOOR, BENCH_SEED, _api_calls
from safediff_core.policies import OraclePlanner, PlannerContext
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig


def _counting(monkeypatch) -> Counter:
    counts: Counter = Counter()
    for name in dir(pybullet):
        function = getattr(pybullet, name)
        if name.startswith("_") or not callable(function) or isinstance(function, type):
            continue

        def wrapper(*args, _name=name, _function=function, **kwargs):
            counts[_name] += 1
            return _function(*args, **kwargs)

        monkeypatch.setattr(pybullet, name, wrapper)
    return counts


def _calls_of_one_tick(monkeypatch, physics_hz: int) -> tuple[Counter, int]:
    env = DoorOpeningEnv(EnvConfig(camera=None, physics_hz=physics_hz))
    try:
        obs, _ = env.reset(seed=BENCH_SEED, options={"door_id": BENCH_DOOR})
        planner = OraclePlanner()
        planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
        target = planner.plan(obs)[0]
        with monkeypatch.context() as patch:
            counts = _counting(patch)
            env.step(target)
        return counts, env.config.substeps
    finally:
        env.close()


def test_bench_api_calls_are_the_steps_calls_per_substep(monkeypatch):
    slow, n_slow = _calls_of_one_tick(monkeypatch, 500)
    fast, n_fast = _calls_of_one_tick(monkeypatch, 1000)
    # what is done once per tick (observation, grasp check) cancels; the rest scales with the substeps
    per_substep = Counter({k: (fast[k] - slow[k]) // (n_fast - n_slow) for k in fast})
    per_substep = +per_substep
    assert per_substep.pop("stepSimulation") == 1

    env = DoorOpeningEnv(EnvConfig(camera=None))
    try:
        env.reset(seed=BENCH_SEED, options={"door_id": BENCH_DOOR})
        calls = _api_calls(env)
        with monkeypatch.context() as patch:
            bench = _counting(patch)
            calls()
    finally:
        env.close()
    assert bench == per_substep

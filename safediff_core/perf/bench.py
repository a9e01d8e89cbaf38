"""Performance figures, each measured next to its reference in the same run.

Absolute times depend on the machine; the ratios (our environment step against a bare physics
step of the same scene, generation with 2 workers against 1) are what carries over. Model figures
time each learned method's planner as the ``quick`` profile trains it (network and sampler,
``training.recipes.planner_configs``); the weights are untrained, which does not change the cost.
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pybullet as p

from safediff_core.policies import OraclePlanner, PlannerContext, run_episode
from safediff_core.policies.rollout import run_episodes_lockstep
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.task.methods import learned_methods
from safediff_core.task.profiles import PROFILES
from safediff_core.utils.atomic import write_json_atomic, write_text_atomic
from safediff_core.utils.provenance import git_commit, machine_description
from safediff_core.utils.threads import set_process_threads

BENCH_DOOR = 4
BENCH_SEED = 11
PLAN_NOTE = (
    "plans are timed with the quick profile's planners (network and sampler); `plan_ms_*` at batch 1 on one "
    "thread through the deployment path (a diffusion planner's traced network), `eager` the same plan without "
    "it, batch 32 eager on 2 threads, as evaluations plan"
)
MODEL_NOTE = (
    "model figures use each method's quick planner with untrained weights: the cost of a plan does not "
    "depend on the weights' values"
)


def _timed(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def _api_calls(env: DoorOpeningEnv):
    """The PyBullet calls one 500 Hz step makes besides ``stepSimulation``, made the same way (state
    reads, Jacobian, inverse dynamics, torque commands, the grasp's force), on the current state."""
    from safediff_core.sim.env import ARM_JOINTS, EE_LINK

    handles = env.handles
    c, robot, door = handles.client, handles.robot, handles.door
    tool_in_link = env.config.tool_in_link.tolist()
    states = p.getJointStates(robot, ARM_JOINTS, physicsClientId=c)
    q, qd = [s[0] for s in states], [s[1] for s in states]
    zeros = [0.0] * 7

    compliant = handles.grasp is None
    zero3 = (0.0, 0.0, 0.0)

    def calls():
        p.getJointStates(robot, ARM_JOINTS, physicsClientId=c)
        p.getLinkState(robot, EE_LINK, physicsClientId=c)
        p.calculateJacobian(robot, EE_LINK, tool_in_link, q, qd, zeros, physicsClientId=c)
        p.calculateInverseDynamics(robot, q, qd, zeros, physicsClientId=c)
        p.setJointMotorControlArray(robot, ARM_JOINTS, p.TORQUE_CONTROL, forces=zeros, physicsClientId=c)
        p.setJointMotorControl2(door, 0, p.TORQUE_CONTROL, force=0.0, physicsClientId=c)
        if compliant:  # the grasp spring's force on handle and tool (zero: the state is left as it is)
            p.applyExternalForce(door, 1, zero3, zero3, p.WORLD_FRAME, physicsClientId=c)
            p.applyExternalForce(robot, EE_LINK, zero3, zero3, p.WORLD_FRAME, physicsClientId=c)
        else:
            p.getConstraintState(handles.grasp, physicsClientId=c)
        p.getJointState(door, 0, physicsClientId=c)

    return calls


def measure_steps(ticks: int = 20) -> dict[str, float]:
    """``physics_step_us`` (bare ``stepSimulation`` of the grasped scene) and ``env_step_us`` (one 500 Hz
    step with the impedance controller and force readout, i.e. a control tick / substeps).

    What bounds the ratio: ``env_step_api_us`` is the step's other PyBullet calls alone, so
    ``env_api_floor_ratio`` = (physics + those calls) / physics is the ratio with no Python work at
    all, and ``env_step_python_us`` the rest (numpy control law, force split, bookkeeping)."""
    env = DoorOpeningEnv(EnvConfig(camera=None))
    try:
        obs, _ = env.reset(seed=BENCH_SEED, options={"door_id": BENCH_DOOR})
        planner = OraclePlanner()
        planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
        tick_s = []
        for _ in range(ticks):
            target = planner.plan(obs)[0]
            start = time.perf_counter()
            obs, *_ = env.step(target)
            tick_s.append(time.perf_counter() - start)
        n = env.config.substeps
        client = env.handles.client
        calls = _api_calls(env)
        api_s = _timed(lambda: [calls() for _ in range(n)], ticks)
        physics_s = _timed(lambda: [p.stepSimulation(physicsClientId=client) for _ in range(n)], ticks)
    finally:
        env.close()
    env_us = 1e6 * statistics.median(tick_s) / n
    physics_us = 1e6 * statistics.median(physics_s) / n
    api_us = 1e6 * statistics.median(api_s) / n
    return {
        "physics_step_us": physics_us,
        "env_step_us": env_us,
        "env_overhead_ratio": env_us / physics_us,
        "env_step_api_us": api_us,
        "env_step_python_us": env_us - physics_us - api_us,
        "env_api_floor_ratio": (physics_us + api_us) / physics_us,
    }


def measure_episode(repeats: int = 3) -> dict[str, float]:
    """``episode_s``: one oracle door opening with 10 Hz camera frames; ``frame_ms`` for one frame."""
    env = DoorOpeningEnv(EnvConfig())
    try:
        results = []

        def episode():
            results.append(run_episode(env, OraclePlanner(), seed=BENCH_SEED, door_id=BENCH_DOOR))

        episode_s = statistics.median(_timed(episode, repeats))
        frame_s = statistics.median(_timed(env.render, 20))
        simulated = float(results[-1].trace["t"].iloc[-1])
    finally:
        env.close()
    return {
        "episode_s": episode_s,
        "episode_simulated_s": simulated,
        "episode_realtime_factor": simulated / episode_s,
        "frame_ms": 1e3 * frame_s,
    }


def measure_generation(workers: tuple[int, ...] = (1, 2), episodes: int = 16) -> dict[str, float]:
    """``generate_eps_per_s`` for each worker count, and the projected hours of the ``paper`` profile."""
    from safediff_core.data.generate import GenerateConfig, generate

    out: dict[str, float] = {}
    for n in workers:
        folder = Path(tempfile.mkdtemp(prefix="safediff-bench-"))
        try:
            config = GenerateConfig(
                split="train",
                out=folder,
                profile="smoke",
                episodes=episodes,
                episodes_per_shard=max(1, episodes // (2 * n)),
                workers=n,
            )
            report = generate(config, progress=False)
            out[f"generate_eps_per_s_{n}w"] = report.generated_episodes / report.seconds
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    paper = PROFILES["paper"]
    total = paper.train_episodes + paper.test_seen_episodes + paper.test_unseen_episodes
    best = max(out.values())
    out["paper_profile_projected_hours"] = total / best / 3600.0
    if len(workers) > 1:
        out["generate_speedup_2w"] = out["generate_eps_per_s_2w"] / out["generate_eps_per_s_1w"]
    return out


def model_inputs(batch: int):
    """Random inputs (image, robot state, force history) of ``batch`` planning calls, in the shapes every
    method reads."""
    import torch

    from safediff_core.models.safediff import SafeDiffConfig

    c = SafeDiffConfig()
    return (
        torch.rand(batch, 3, c.image_size, c.image_size),
        torch.randn(batch, c.robot_state_dim),
        torch.randn(batch, c.force_history, 3),
    )


def _plan_latency(model, plans: int) -> dict[str, float]:
    """Batch 1 on one thread through the deployment path (a diffusion model's traced denoiser) and
    eager; batch 32 eager on the caller's threads, per environment (how evaluations plan)."""
    from safediff_core.models.traced import TracedDenoiser
    from safediff_core.utils.threads import torch_threads

    def plan(inputs, denoiser=None):
        return model.sample(*inputs, denoiser=denoiser) if model.stochastic else model.sample(*inputs)

    traced = TracedDenoiser(model.net) if model.stochastic else None
    single = model_inputs(1)
    with torch_threads(1):
        plan(single, traced)  # warm-up (and the trace)
        latencies = sorted(_timed(lambda: plan(single, traced), plans))
        eager = statistics.median(_timed(lambda: plan(single), plans))
    batched = model_inputs(32)
    per_env = statistics.median(_timed(lambda: plan(batched), max(2, plans // 10))) / 32
    return {
        "plan_ms_p50": 1e3 * latencies[len(latencies) // 2],
        "plan_ms_p90": 1e3 * latencies[int(0.9 * (len(latencies) - 1))],
        "plan_ms_p50_eager": 1e3 * eager,
        "plan_ms_batch32_per_env": 1e3 * per_env,
    }


def quick_planner(method: str):
    """``method``'s planner as the ``quick`` profile trains it, untrained."""
    from safediff_core.models.registry import build_model
    from safediff_core.training.recipes import planner_configs

    return build_model(method, *planner_configs("quick", method))


def measure_model(plans: int = 20, threads: int = 2) -> dict[str, float]:
    """Plan latency of every learned method's ``quick`` planner (:func:`quick_planner`), SafeDiff's
    plain and every other method's suffixed with its name (:func:`_plan_latency`; batch 32 on
    ``threads`` threads); the training throughput of SafeDiff's network on ``threads`` threads."""
    import torch

    set_process_threads(threads)
    out: dict[str, float] = {}
    for method in learned_methods():
        torch.manual_seed(0)
        repeats = plans if method == "safediff" else max(5, plans // 2)
        figures = _plan_latency(quick_planner(method).eval(), repeats)
        out.update(figures if method == "safediff" else {f"{k}_{method}": v for k, v in figures.items()})
    from safediff_core.models.registry import build_model
    from safediff_core.training.recipes import diffusion_config_for_profile, model_config_for_profile

    torch.manual_seed(0)  # the network SafeDiff trains from the data (a distilled student learns from it)
    network = model_config_for_profile("quick", "safediff"), diffusion_config_for_profile("quick", "safediff")
    model = build_model("safediff", *network).train()
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)
    image, state, force = model_inputs(64)
    batch = {"image": image, "state": state, "force_history": force, "label": torch.rand(64, 16, 7) * 2 - 1}

    def step():
        loss = model.compute_loss(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    out["train_samples_per_s"] = 64 / statistics.median(_timed(step, 3))
    return out


class PlanThenFollowProbe:
    """A timing probe, not a planner to evaluate: runs the SafeDiff planner at every tick (its full
    cost) but executes the oracle's plan.

    With untrained weights the sampled plans would end an episode within a tick or two, which
    would time almost nothing but resets; following the oracle keeps episodes at their real length.
    """

    def __init__(self, learned) -> None:
        self.learned, self.oracle = learned, OraclePlanner()
        self.horizon = self.oracle.horizon

    def reset(self, context: PlannerContext) -> None:
        self.learned.reset(context)
        self.oracle.reset(context)

    def plan(self, obs):
        self.learned.plan(obs)
        return self.oracle.plan(obs)


def _plan_all_then_follow(planners, observations):
    """Lockstep version of :class:`PlanThenFollowProbe`: one batched SafeDiff call for every env."""
    from safediff_core.policies.learned import plan_batch

    plan_batch([p.learned for p in planners], observations)
    return [p.oracle.plan(obs) for p, obs in zip(planners, observations, strict=True)]


def measure_closed_loop(episodes: int = 2, batch: int = 32) -> dict[str, float]:
    """``eval_scenarios_per_s``: SafeDiff replanning at 10 Hz from camera, state and force, in one
    process with 2 torch threads (see :class:`PlanThenFollowProbe`); ``eval_scenarios_per_s_batch``:
    the same with ``batch`` environments in lockstep, planned in one model call (``evaluate --batch``).

    What bounds it: ``eval_plan_seconds_per_scenario`` is the planning alone at that batch (control
    ticks per scenario times the batched plan's cost per environment), ``eval_env_seconds_per_scenario``
    the rest (stepping, rendering, bookkeeping); their sum is what one process spends per scenario."""
    from safediff_core.models.checkpoint import save_checkpoint
    from safediff_core.models.normalizer import Normalizer
    from safediff_core.policies.learned import LearnedPlanner
    from safediff_core.task.scenarios import scenario_set

    folder = Path(tempfile.mkdtemp(prefix="safediff-bench-"))
    env = DoorOpeningEnv(EnvConfig())
    envs = [env]
    try:
        normalizer = Normalizer([-1.0] * 27, [1.0] * 27, [-1.0] * 7, [1.0] * 7, [50.0] * 3)
        save_checkpoint(folder, quick_planner("safediff"), "safediff", normalizer)
        set_process_threads(2)
        planner = PlanThenFollowProbe(LearnedPlanner.from_checkpoint(folder))
        ticks = 0
        start = time.perf_counter()
        for scenario in scenario_set("test_unseen", episodes):
            ticks += len(run_episode(env, planner, seed=scenario.seed, door_id=scenario.door_id).trace)
        seconds = time.perf_counter() - start
        envs += [DoorOpeningEnv(EnvConfig()) for _ in range(batch - 1)]
        planners = [planner] + [PlanThenFollowProbe(planner.learned.replica()) for _ in range(batch - 1)]
        plan_seconds = 0.0

        def timed_plan_many(planners_, observations):
            nonlocal plan_seconds
            start_plan = time.perf_counter()
            plans = _plan_all_then_follow(planners_, observations)
            plan_seconds += time.perf_counter() - start_plan
            return plans

        start = time.perf_counter()
        run_episodes_lockstep(envs, planners, scenario_set("test_unseen", batch), plan_many=timed_plan_many)
        batched_seconds = time.perf_counter() - start
    finally:
        for environment in envs:
            environment.close()
        shutil.rmtree(folder, ignore_errors=True)
    return {
        "eval_scenarios_per_s": episodes / seconds,
        "eval_ticks_per_s": ticks / seconds,
        "eval_scenarios_per_s_batch": batch / batched_seconds,
        "eval_batch": batch,
        "eval_plan_seconds_per_scenario": plan_seconds / batch,
        "eval_env_seconds_per_scenario": (batched_seconds - plan_seconds) / batch,
    }


def run_bench(out_path: Path, quick: bool = False) -> dict:
    """Measure every available figure and write them, with the machine and commit, to ``out_path``."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    start = time.perf_counter()
    figures: dict = {}
    figures.update(measure_steps(ticks=5 if quick else 20))
    figures.update(measure_episode(repeats=1 if quick else 3))
    figures.update(measure_generation(workers=(1,) if quick else (1, 2), episodes=2 if quick else 16))
    figures.update(measure_model(plans=3 if quick else 20))
    figures.update(measure_closed_loop(episodes=1 if quick else 2, batch=2 if quick else 32))
    record = {
        "figures": figures,
        "notes": {"model": MODEL_NOTE, "plan": PLAN_NOTE},
        "pending": {},
        "targets": dict(TARGETS),
        "git_commit": git_commit(),
        "machine": machine_description(),
        "bench_wall_time_s": time.perf_counter() - start,
    }
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out_path, record)
    write_text_atomic(out_path.with_suffix(".md"), bench_markdown(record))
    return record


TARGETS: dict[str, str] = {
    "env_overhead_ratio": "<= 3",
    "episode_s": "<= 0.15",
    "frame_ms": "<= 1.5",
    "plan_ms_p50": "<= 5",
    "eval_scenarios_per_s_batch": ">= 6",
}
"""The figures the project holds itself to (a figure's key, or a ratio's), on a 2-core CPU: the step within
3x a bare physics step, an oracle episode with a frame at every tick within 0.15 s, a frame within 1.5 ms,
a plan within the paper's 5 ms budget, and batched learned evaluation at 6 scenarios/s or more."""


def _target(key: str, unit: str = "", suffix: str = "") -> str:
    """A row's target text, or empty where the figure has none."""
    return f"{TARGETS[key]}{unit}{suffix}" if key in TARGETS else ""


def table_rows() -> tuple[tuple, ...]:
    """The bench table's rows (key, unit, reference key, its label, ratio key, target), with a latency row
    for every learned method but SafeDiff (whose figures are the plain keys), as the records say now."""
    return (
        (
            "env_step_us",
            "µs",
            "physics_step_us",
            "bare physics step (µs)",
            "env_overhead_ratio",
            _target("env_overhead_ratio", suffix=" (ratio)"),
        ),
        (
            "env_step_api_us",
            "µs",
            "physics_step_us",
            "bare physics step (µs)",
            "env_api_floor_ratio",
            "ratio with no Python work",
        ),
        ("env_step_python_us", "µs", None, None, None, "control-law call, force split, bookkeeping"),
        (
            "episode_s",
            "s",
            "episode_simulated_s",
            "simulated seconds",
            "episode_realtime_factor",
            _target("episode_s", " s"),
        ),
        ("frame_ms", "ms", None, None, None, _target("frame_ms", " ms")),
        ("generate_eps_per_s_2w", "episodes/s", "generate_eps_per_s_1w", "1 worker", "generate_speedup_2w", ""),
        ("paper_profile_projected_hours", "h", None, None, None, ""),
        ("plan_ms_p50", "ms", "plan_ms_p50_eager", "eager (ms)", None, _target("plan_ms_p50", " ms")),
        ("plan_ms_p90", "ms", "plan_ms_batch32_per_env", "batch 32, per env (ms)", None, ""),
        *(
            (f"plan_ms_p50_{m}", "ms", f"plan_ms_batch32_per_env_{m}", "batch 32, per env (ms)", None, "")
            for m in learned_methods()
            if m != "safediff"
        ),
        ("eval_scenarios_per_s", "scenarios/s", "eval_ticks_per_s", "control ticks/s", None, ""),
        (
            "eval_scenarios_per_s_batch",
            "scenarios/s",
            "eval_scenarios_per_s",
            "one env at a time",
            None,
            _target("eval_scenarios_per_s_batch"),
        ),
        (
            "eval_plan_seconds_per_scenario",
            "s",
            "eval_env_seconds_per_scenario",
            "environment (s)",
            None,
            "batched planning per scenario",
        ),
        ("train_samples_per_s", "samples/s", None, None, None, ""),
    )


def bench_markdown(record: dict) -> str:
    """The README-ready table of a bench record (generated, so no number is ever typed by hand)."""
    f = record["figures"]
    lines = [
        f"Bench at commit `{record['git_commit'][:12]}` on {record['machine']['cpu_count']} cores "
        f"({record['machine']['processor']}, Python {record['machine']['python']}); "
        f"`python -m safediff_core bench` took {record['bench_wall_time_s']:.0f} s.",
        "",
        "| figure | value | reference (same run) | ratio | target |",
        "|---|---|---|---|---|",
    ]
    for key, unit, ref, ref_label, ratio, target in table_rows():
        if key not in f:  # ``--quick`` skips the 2-worker generation
            continue
        reference = f"{ref_label}: {f[ref]:.3g}" if ref in f else ""
        ratio_text = f"{f[ratio]:.2f}" if ratio in f else ""
        lines.append(f"| `{key}` | {f[key]:.3g} {unit} | {reference} | {ratio_text} | {target} |")
    lines += ["", *(f"Note: {note}." for note in record["notes"].values())]
    return "\n".join(lines) + "\n"

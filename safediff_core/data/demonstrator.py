"""The demonstrator: the oracle's safe plan, executed with the paper's decaying perturbations.

SafeDoorManip50k teaches calibration by showing the model states that are *off* the safe arc
together with the forces this causes. Each episode therefore has 5-6 perturbation cycles: at time
``t0`` the executed target jumps by ``a`` in a random direction orthogonal to the arc's tangent
(so the whole offset becomes harmful force, about ``K * a``), and the offset decays as
``A(t) = a exp(-k (t - t0))`` (a ~ U(3, 18) mm, k ~ U(1.2, 1.8) 1/s, drawn per episode in
:class:`~safediff_core.sim.randomization.EpisodeParams`). The **label** recorded at every tick is the
oracle's plan, the next ``L`` safe states on the true arc, never the perturbed target: the model
must learn to map "I feel this force" to "the safe states are over there".

**Under a push on the tool** (an environment with a ``tool_lean`` or ``tool_bump`` disturbance) the
demonstrator knows the push it applies, and its labels compensate it
(:func:`~safediff_core.policies.privileged.push_compensated`):
each safe state moves against the push's harmful part by ``P / K``, so the arm's spring cancels what
the handle would otherwise take. The planner only feels the push through the handle's force.

**The force-reactive demonstrator** (``demonstrator="reactive"``, ``policies.demonstrators.DEMONSTRATORS``) labels with
the oracle's plan plus a relief computed by a fixed law from the observation alone
(:class:`~safediff_core.policies.reactive.ReliefLaw`: the state and the force window), and never reads
the push: under a lean its labels move with the force the lean causes, and under its own perturbation
cycles with the force those cause, so what the label asks for can be read from the inputs.

**On-policy relabelling** (DAgger, Ross et al. 2011): with an ``executor`` (a trained planner) the
executed target is the executor's first planned state instead of the perturbed oracle's, and the
label is still the oracle's plan. The oracle's plan is a function of the observation and the true
arc alone, so every state the learned policy drifts into gets its exact safe label: the data
cover the states a closed loop of that model visits, which demonstrations alone never show.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from safediff_core.data.schema import Demonstration
from safediff_core.errors import ConfigError
from safediff_core.policies import OraclePlanner, PlannerContext
from safediff_core.policies.planners import ArcFollowerConfig, Planner
from safediff_core.policies.privileged import push_compensated
from safediff_core.sim.arc import Z_AXIS, DoorArc
from safediff_core.sim.env import DoorOpeningEnv
from safediff_core.sim.randomization import EpisodeParams
from safediff_core.sim.transforms import quat_from_axis_angle, quat_multiply


def perturbation_offset(params: EpisodeParams, arc: DoorArc, angle: float, t: float) -> np.ndarray:
    """Sum of the active perturbation cycles at time ``t`` (world offset of the target, m).

    Each cycle's direction is the angle ``phi`` in the plane orthogonal to the arc's tangent at the
    door's current angle, spanned by the horizontal radial direction and the vertical.
    """
    offset = np.zeros(3)
    if not params.perturbation_amplitudes:
        return offset
    tangent = arc.tangent(angle)
    radial = np.cross(Z_AXIS, tangent)
    for a, k, phi, t0 in zip(
        params.perturbation_amplitudes,
        params.perturbation_decays,
        params.perturbation_directions,
        params.perturbation_starts,
        strict=True,
    ):
        if t >= t0:
            offset += a * np.exp(-k * (t - t0)) * (np.cos(phi) * radial + np.sin(phi) * Z_AXIS)
    return offset


def perturbation_rotation(params: EpisodeParams, t: float) -> np.ndarray:
    """Sum of the active cycles' orientation offsets at time ``t`` (rotation vector, rad; world frame)."""
    rotation = np.zeros(3)
    for vector, k, t0 in zip(
        params.perturbation_rotations, params.perturbation_decays, params.perturbation_starts, strict=False
    ):
        if t >= t0:
            rotation += np.exp(-k * (t - t0)) * np.asarray(vector)
    return rotation


def perturbed_action(label_state: np.ndarray, offset: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """The executed target: the safe state moved by ``offset`` and turned by ``rotation`` (world frame)."""
    action = np.array(label_state, dtype=np.float64, copy=True)
    action[:3] += offset
    angle = float(np.linalg.norm(rotation))
    if angle > 0.0:
        action[3:] = quat_multiply(quat_from_axis_angle(rotation / angle, angle), action[3:])
    return action


def record_demonstration(
    env: DoorOpeningEnv,
    *,
    seed: int,
    door_id: int,
    expert: ArcFollowerConfig | None = None,
    on_tick: Callable[[DoorOpeningEnv], None] | None = None,
    executor: Planner | None = None,
    execute: int = 1,
    demonstrator: OraclePlanner | None = None,
) -> Demonstration:
    """Run the perturbed expert for one episode and record every tick.

    ``expert``: the oracle's schedule (default: 16 planned states, the paper's arm).
    ``on_tick(env)`` is called after the reset and after every tick (e.g. a meshcat recorder).
    ``executor``: execute this planner's states, unperturbed, and label with the oracle (on-policy
    relabelling, see the module docstring); ``offsets`` then hold how far the executed target was
    from the oracle's. ``execute``: the executor plans every that many ticks and its plan's states
    run one per tick in between, as in a closed loop that executes chunks (the oracle labels every
    tick all the same). ``demonstrator``: the labelling planner (``policies.demonstrators.labeller``;
    default the oracle on ``expert``'s schedule); only the plain oracle compensates a push on the tool, reading it.
    """
    if execute < 1 or (executor is None and execute != 1):
        raise ConfigError(f"execute must be >= 1, and > 1 only with an executor; got {execute}")
    if env.config.camera is None:
        raise ConfigError("demonstrations record images: build the environment with a camera")
    obs, _ = env.reset(seed=seed, options={"door_id": door_id})
    planner = demonstrator or OraclePlanner(expert or ArcFollowerConfig())
    compensates = type(planner) is OraclePlanner and env.config.disturbance is not None
    compensates = compensates and env.config.disturbance.acts_on == "tool"
    planner.reset(PlannerContext.of(env, np.random.default_rng([seed, 0x5AFED1FF])))
    if executor is not None:
        executor.reset(PlannerContext.of(env, np.random.default_rng([seed, 0xE8EC])))
    rows: dict[str, list] = {
        k: []
        for k in (
            "images",
            "states",
            "force_histories",
            "door_angles",
            "labels",
            "actions",
            "offsets",
            "harmful",
            "effective",
        )
    }
    info: dict = {"failure": None}
    done = False
    chunk: np.ndarray | None = None
    if on_tick is not None:
        on_tick(env)
    while not done:
        angle = env.privileged_door_angle()  # the true hinge angle, recorded for the dataset's metadata
        label = planner.plan(obs)
        if compensates:
            label = push_compensated(label, env, env.arc, angle)
        if executor is None:
            t_next = (env.tick + 1) / env.config.control_hz
            offset = perturbation_offset(env.params, env.arc, angle, t_next)
            action = perturbed_action(label[0], offset, perturbation_rotation(env.params, t_next))
        else:
            step = env.tick % execute
            if step == 0:
                chunk = np.asarray(executor.plan(obs), dtype=np.float64)
            action = chunk[step]
            offset = action[:3] - label[0, :3]
        rows["images"].append(obs["image"])
        rows["states"].append(obs["state"])
        rows["force_histories"].append(obs["force_history"])
        rows["door_angles"].append(np.float32(angle))
        rows["labels"].append(label)
        rows["actions"].append(action)
        rows["offsets"].append(offset)
        obs, _, terminated, truncated, info = env.step(action)
        rows["harmful"].append(info["harmful_force"])
        rows["effective"].append(info["effective_force"])
        if on_tick is not None:
            on_tick(env)
        done = terminated or truncated
    arrays = {k: np.asarray(v) for k, v in rows.items()}
    return Demonstration(
        params=env.params,
        images=arrays["images"].astype(np.uint8),
        states=arrays["states"].astype(np.float32),
        force_histories=arrays["force_histories"].astype(np.float32),
        door_angles=arrays["door_angles"].astype(np.float32),
        labels=arrays["labels"].astype(np.float32),
        actions=arrays["actions"].astype(np.float32),
        offsets=arrays["offsets"].astype(np.float32),
        harmful=arrays["harmful"].astype(np.float32),
        effective=arrays["effective"].astype(np.float32),
        failure=info["failure"],
        meta={"final_angle_deg": info.get("door_angle_deg", 0.0), "radius": env.arc.radius},
    )

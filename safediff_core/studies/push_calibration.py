"""Calibrating a push by what it does to a free body: the travel of a free door's handle (``door_push``)
or of the free tool (``tool_bump``) under one pulse, in the simulator itself.

"Free" is the environment with the grasp let go (a grasp spring of no stiffness and no damping): the
door then turns on its hinge against its friction and stiffness alone, and the tool is held only by the
arm's impedance controller at its start pose. The paper's 3 cm of deviation is what such a push gives
the body it hits; :func:`impulse_for_travel` finds the impulse that gives it, by bisection.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.sim.disturbance import DisturbanceConfig
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.utils.measurement import write_measurement

SAMPLE_HZ = 100
"""How often the free body's position is read (10 ms: a tenth of the free tool's swing)."""
AFTER_PUSH_S = 0.6
"""How long after the push's onset the travel is watched: the free tool swings back within it, the
free door's handle stops against its friction."""


def free_travel(
    disturbance: DisturbanceConfig,
    door_id: int,
    hinge_friction: float,
    hinge_stiffness: float,
    scale: float = 1.0,
) -> float:
    """Peak travel (m) of the handle (``door_push``) or the tool (``tool_bump``, ``tool_lean``) away from
    where it was at the first push's onset, with the grasp let go."""
    if disturbance.acts_on == "target":
        raise ConfigError("a setpoint jump moves no body: its size is the jump itself")
    onset = 1.0 / disturbance.frequency_hz
    config = EnvConfig(
        camera=None,
        control_hz=SAMPLE_HZ,
        max_duration_s=onset + AFTER_PUSH_S,
        grasp_stiffness=1e-9,
        grasp_damping=0.0,
        max_grasp_error_m=10.0,
        disturbance=disturbance,
    )
    env = DoorOpeningEnv(config)
    try:
        env.reset(seed=0, options={"door_id": door_id})
        params = dataclasses.replace(
            env.params,
            scale=scale,
            position_offset=(0.0, 0.0, 0.0),
            hinge_friction=hinge_friction,
            hinge_stiffness=hinge_stiffness,
        )
        obs, _ = env.reset(seed=0, options={"params": params})
        hold = np.concatenate([obs["state"][:3], obs["state"][3:7]]).astype(np.float64)
        positions, times = [], []
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(hold)
            body = env.arc.position(env.privileged_door_angle()) if disturbance.acts_on == "door" else obs["state"][:3]
            positions.append(np.asarray(body, dtype=float))
            times.append(info["time"])
            done = terminated or truncated
    finally:
        env.close()
    positions, times = np.asarray(positions), np.asarray(times)
    before = positions[np.searchsorted(times, onset) - 1]
    after = positions[times >= onset]
    return float(np.max(np.linalg.norm(after - before, axis=1)))


def impulse_for_travel(
    disturbance: DisturbanceConfig,
    travel_m: float,
    door_id: int,
    hinge_friction: float,
    hinge_stiffness: float,
    low: float = 0.05,
    high: float = 20.0,
    tolerance: float = 0.01,
) -> float:
    """The impulse (N s) whose pulse moves the free body ``travel_m``, within ``tolerance`` of it
    (relative), by bisection on :func:`free_travel` (which grows with the impulse)."""
    for _ in range(40):
        mid = math.sqrt(low * high)
        travel = free_travel(dataclasses.replace(disturbance, impulse_ns=mid), door_id, hinge_friction, hinge_stiffness)
        if abs(travel / travel_m - 1.0) <= tolerance:
            return mid
        low, high = (mid, high) if travel < travel_m else (low, mid)
    raise ConfigError(f"no impulse in [{low}, {high}] N s moves the free body {travel_m} m")


PAPER_DEVIATION_M = 0.03
"""The paper's positional deviation of each impulse."""
CALIBRATION_DOORS = tuple(range(0, 57, 4))
"""Every fourth catalogue door (seen and unseen): the door push's impulse grows with the door's inertia."""


def calibration_table(
    kinds: tuple[str, ...] = ("door_push", "tool_bump"), doors: tuple[int, ...] = CALIBRATION_DOORS
) -> list[dict]:
    """Per kind and door, the impulse that moves the free body :data:`PAPER_DEVIATION_M`, at the
    randomisation's median hinge friction and stiffness (the middle of its U(1, 10) ranges)."""
    from safediff_core.sim.disturbance import disturbance_of_kind
    from safediff_core.sim.randomization import RandomizationConfig

    ranges = RandomizationConfig()
    friction = float(np.mean(ranges.hinge_friction_range))
    stiffness = float(np.mean(ranges.hinge_stiffness_range))
    rows = []
    for kind in kinds:
        for door in doors:
            impulse = impulse_for_travel(disturbance_of_kind(kind), PAPER_DEVIATION_M, door, friction, stiffness)
            rows.append(
                {
                    "kind": kind,
                    "door": door,
                    "hinge_friction": friction,
                    "hinge_stiffness": stiffness,
                    "impulse_ns": impulse,
                }
            )
    return rows


def calibration_markdown(record: dict) -> str:
    """The calibration table: per kind the median impulse and its range over the doors, then every row."""
    import pandas as pd

    rows = pd.DataFrame(record["figures"]["rows"])
    summary = rows.groupby("kind")["impulse_ns"].agg(["median", "min", "max"]).reset_index()
    lean = record["figures"].get("lean_free_travel_m")
    lines = [
        f"Push calibration: the impulse (N s, a 50 ms half-sine) that moves the free body "
        f"{PAPER_DEVIATION_M * 100:.0f} cm (the handle of a free door for `door_push`, the free tool for "
        "`tool_bump`; the first push of seed 0), at the randomisation's median hinge friction and stiffness, "
        f"on every fourth catalogue door. Commit `{record['git_commit'][:12]}`, {record['wall_time_s']:.0f} s.",
        "",
        summary.to_markdown(index=False, floatfmt=".3f"),
        "",
    ]
    if lean is not None:
        lines += [f"For scale: the 25 N lean held 0.3 s moves the free tool {100 * lean:.1f} cm (door 36).", ""]
    return "\n".join([*lines, rows.to_markdown(index=False, floatfmt=".3f"), ""])


LEAN_TRAVEL_DOOR = 36
"""The door the lean's free travel is measured at (any would do: with the grasp let go the tool moves alone)."""


def main(out: Path) -> str:
    """``benchmarks/push_calibration.py``: :func:`calibration_table` and the lean's free travel at the
    randomisation's median hinge (for its story, not its size) as the record ``out``; returns its markdown."""
    from safediff_core.sim.disturbance import disturbance_of_kind
    from safediff_core.sim.randomization import RandomizationConfig

    ranges = RandomizationConfig()
    friction, stiffness = float(np.mean(ranges.hinge_friction_range)), float(np.mean(ranges.hinge_stiffness_range))

    def measure() -> dict:
        lean = free_travel(disturbance_of_kind("tool_lean"), LEAN_TRAVEL_DOOR, friction, stiffness)
        return {"rows": calibration_table(), "lean_free_travel_m": lean}

    write_measurement(out, measure, calibration_markdown)
    return Path(out).with_suffix(".md").read_text()

"""Non-learned planners: the privileged oracle and a geometric planner with a noisy hinge estimate.

Both plan along a circular arc. The oracle uses the true arc and the true door angle, so its targets
lie on the handle's real path and only the controller's tracking lag produces force. The geometric
planner is the simplest stand-in for vision error: it believes the hinge is ``hinge_error_m`` away
from where it is (in a random horizontal direction) and may add a constant ``lateral_offset_m``; it
estimates the door angle from the tool position about its *believed* hinge, as a real robot would.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.sim.arc import DoorArc
from safediff_core.sim.stiffness import PAPER_ARM_STIFFNESS, check_arm_stiffness, series_stiffness

if TYPE_CHECKING:
    from safediff_core.sim.env import DoorOpeningEnv


@dataclass(frozen=True)
class PlannerContext:
    """What a planner may know at the start of an episode.

    ``arc`` is privileged (the true geometry): the oracle and the geometric planner's error model use
    it; learned planners must ignore it.
    """

    arc: DoorArc
    goal_angle: float
    """Door angle (rad) at which the episode ends."""
    rng: np.random.Generator
    """Planner-side randomness (e.g. the geometric planner's hinge error direction)."""
    door_angle: Callable[[], float] | None = None
    """The true hinge angle now (rad), privileged like ``arc``: the oracle reads it at every plan. The
    observation does not carry it (a robot does not measure it)."""

    @classmethod
    def of(cls, env: DoorOpeningEnv, rng: np.random.Generator) -> PlannerContext:
        """The context of ``env``'s current episode: its true arc, goal and hinge angle."""
        return cls(env.arc, env.config.goal_angle, rng, env.privileged_door_angle)


class Planner(Protocol):
    """The interface of every method: reset per episode, then plan from observations."""

    horizon: int

    def reset(self, context: PlannerContext) -> None:
        """Start a new episode."""

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Return the next ``horizon`` planned tool states, shape ``(L, 7)``."""


@dataclass
class ArcFollowerConfig:
    """How a circular-arc planner advances along its arc.

    The plan starts ``lead`` metres of arc ahead of where the planner estimates the door to be, and
    its states are spaced at the desired speed. The lead is what the impedance controller turns into
    pulling force (about ``K * lead``), so it is set by a proportional speed regulator,

        lead = clip(ramp * lead_bias_m + speed_gain_s * (ramp * speed_m_s - v_tool), 0, max_lead_m),

    with ``v_tool`` the tool's speed along the arc (from the EE velocity in the robot state) and
    ``ramp`` growing with the door angle (a step start would jolt the arm). A stiff door slows the
    tool, which raises the lead and the pull; a door that stops is never run away from (the lead is
    capped).

    The plan is a function of the current observation alone (door angle, tool velocity): there is
    no hidden commanded phase or clock. That matters for learning from it: a demonstrator with
    internal state (an integrated phase, a time ramp) produces labels the observation does not
    determine, and a policy with force input then learns to read that hidden state back from the
    pulling force, a feedback loop once it acts on its own forces.
    """

    horizon: int = 16
    """L: planned states per call (one per 0.1 s tick)."""
    speed_m_s: float = 0.12
    """Desired speed of the grasp point along the arc once ramped up. The arm's own inertia makes
    harmful force grow with speed even on the exact arc."""
    ramp_deg: float = 8.0
    """Lead and desired speed ramp up linearly over this much door opening."""
    ramp_floor: float = 0.6
    """Fraction of the full lead and speed at the closed door, so that the door starts moving against
    stiction. The compliant grasp (in series with the arm) pulls less per metre of lead than the rigid
    one did, so it needs a higher floor ("Oracle lead schedule" in
    ``benchmarks/results/design_decisions.md``)."""
    lead_bias_m: float = 0.02
    """Lead at zero speed error, once ramped up: enough to overcome the stiffest doors' friction
    without a high-gain lead that jitters on the 10 Hz velocity reading (same record)."""
    speed_gain_s: float = 0.05
    """Extra lead per unit of speed shortfall (m per m/s)."""
    max_lead_m: float = 0.03
    """Largest arc distance between the first planned state and the estimated door position."""
    overshoot_deg: float = 5.0
    """Planned angles stop this far past the goal (the episode ends at the goal)."""
    control_hz: int = 10
    """Rate at which ``plan`` is called (one planned state per tick)."""

    def __post_init__(self) -> None:
        if self.horizon < 1:
            raise ConfigError(f"horizon must be >= 1, got {self.horizon}")
        if self.speed_m_s <= 0 or self.max_lead_m <= 0:
            raise ConfigError(f"speed_m_s and max_lead_m must be > 0, got {self.speed_m_s}, {self.max_lead_m}")
        if self.ramp_deg <= 0 or not 0 < self.ramp_floor <= 1:
            raise ConfigError(f"need ramp_deg > 0 and 0 < ramp_floor <= 1, got {self.ramp_deg}, {self.ramp_floor}")


LEAD_EXPONENT = 0.4
"""How the lead (``lead_bias_m`` and ``max_lead_m``) scales with the arm: x r**LEAD_EXPONENT, with
r = K_s(3 kN/m) / K_s(K_a) (:func:`schedule_for_arm_stiffness`)."""
GAIN_EXPONENT = 4.0
"""How the speed regulator's gain (``speed_gain_s``) scales with the arm: x r**GAIN_EXPONENT."""


def schedule_for_arm_stiffness(
    config: ArcFollowerConfig,
    arm_stiffness: float | None,
    lead_exponent: float = LEAD_EXPONENT,
    gain_exponent: float = GAIN_EXPONENT,
) -> ArcFollowerConfig:
    """``config``'s lead schedule for an arm of impedance stiffness ``arm_stiffness`` (N/m; ``None``:
    ``config`` itself, the paper's arm).

    The lead is a pull in disguise (about ``K_s x lead``, the arm and the grasp in series,
    :mod:`safediff_core.sim.stiffness`). Today's schedule on a stiffer arm pulls harder and runs
    faster (at 8 kN/m: 6.0 N of mean harmful force instead of 1.0, 10 % of the doors over the peak
    limit); keeping the pull itself (the lead x r) leaves the speed regulator oscillating, the pull
    changing sign every few ticks, and a quarter of the doors short of the goal at the time limit.
    Scaling the lead by r**LEAD_EXPONENT and the regulator's gain by r**GAIN_EXPONENT, the exponents
    fitted on the oracle on ``val`` scenarios (:mod:`safediff_core.studies.arm_schedule`: every door
    open, in the time it takes on the paper's arm), opens the doors at 5 and 8 kN/m as at 3
    (``benchmarks/results/arm_stiffness_schedule.md``). A robot knows its own controller's gain, so
    every arc-following planner may use it.
    """
    if arm_stiffness is None:
        return config
    check_arm_stiffness(arm_stiffness, "arm_stiffness")
    r = series_stiffness(PAPER_ARM_STIFFNESS) / series_stiffness(arm_stiffness)
    lead = r**lead_exponent
    return dataclasses.replace(
        config,
        lead_bias_m=config.lead_bias_m * lead,
        max_lead_m=config.max_lead_m * lead,
        speed_gain_s=config.speed_gain_s * r**gain_exponent,
    )


class _ArcFollower(abc.ABC):
    """Shared logic: plan ``horizon`` states ahead of an angle estimate along a believed arc."""

    def __init__(self, config: ArcFollowerConfig | None = None) -> None:
        self.config = config or ArcFollowerConfig()
        self.horizon = self.config.horizon
        self._arc: DoorArc | None = None
        self._limit = 0.0

    @abc.abstractmethod
    def _believed_arc(self, context: PlannerContext) -> DoorArc:
        """The arc this planner thinks the handle moves on."""

    @abc.abstractmethod
    def _angle_estimate(self, obs: dict[str, np.ndarray]) -> float:
        """The door angle this planner thinks the door is at."""

    def reset(self, context: PlannerContext) -> None:
        self._arc = self._believed_arc(context)
        self._limit = context.goal_angle + math.radians(self.config.overshoot_deg)

    def ramp(self, angle: float) -> float:
        """Fraction of the full pull with the door at ``angle`` (rad): ``ramp_floor`` at the closed
        door, 1 from ``ramp_deg`` on."""
        cfg = self.config
        return min(1.0, cfg.ramp_floor + (1.0 - cfg.ramp_floor) * max(angle, 0.0) / math.radians(cfg.ramp_deg))

    def desired_speed(self, angle: float) -> float:
        """Speed along the arc the planner aims for with the door at ``angle`` (rad)."""
        return self.config.speed_m_s * self.ramp(angle)

    def lead(self, angle: float, tool_velocity: np.ndarray) -> float:
        """Arc distance (m) of the first planned state ahead of ``angle``: the speed regulator."""
        cfg = self.config
        v_tool = float(np.dot(tool_velocity, self._arc.tangent(angle)))
        lead = self.ramp(angle) * cfg.lead_bias_m + cfg.speed_gain_s * (self.desired_speed(angle) - v_tool)
        return min(max(lead, 0.0), cfg.max_lead_m)

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if self._arc is None:
            raise RuntimeError("plan() before reset()")
        cfg = self.config
        estimate = self._angle_estimate(obs)
        tool_velocity = np.asarray(obs["state"][7:10], dtype=float)
        start = min(estimate + self._arc.arc_step(self.lead(estimate, tool_velocity)), self._limit)
        step = self._arc.arc_step(self.desired_speed(estimate) / cfg.control_hz)
        angles = start + step * np.arange(self.horizon)
        return self._plan_poses(np.minimum(angles, self._limit))

    def _plan_poses(self, angles: np.ndarray) -> np.ndarray:
        return self._arc.poses(angles)


class OraclePlanner(_ArcFollower):
    """Privileged expert: the true arc, the true door angle. The reference for force safety."""

    def reset(self, context: PlannerContext) -> None:
        if context.door_angle is None:
            raise ConfigError(
                "the oracle plans from the true door angle: build its context with PlannerContext.of(env, rng)"
            )
        self._door_angle = context.door_angle
        super().reset(context)

    def _believed_arc(self, context: PlannerContext) -> DoorArc:
        return context.arc

    def _angle_estimate(self, obs: dict[str, np.ndarray]) -> float:
        return self._door_angle()


class GeometricPlanner(_ArcFollower):
    """Arc from a hinge estimate that is ``hinge_error_m`` off, plus an optional lateral offset.

    The believed arc passes through the tool's start point (the robot knows where its hand is) but
    turns about the wrong centre, so the error grows with the opening angle, like a vision system's
    misjudged door size. ``lateral_offset_m`` shifts every target along the closed door's panel
    direction (orthogonal to the initial tangent), like a miscalibrated camera.
    """

    def __init__(
        self,
        hinge_error_m: float = 0.03,
        lateral_offset_m: float = 0.0,
        config: ArcFollowerConfig | None = None,
    ) -> None:
        super().__init__(config)
        if hinge_error_m < 0:
            raise ConfigError(f"hinge_error_m must be >= 0, got {hinge_error_m}")
        self.hinge_error_m = hinge_error_m
        self.lateral_offset_m = lateral_offset_m
        self._offset = np.zeros(3)

    def _believed_arc(self, context: PlannerContext) -> DoorArc:
        true = context.arc
        bearing = context.rng.uniform(0.0, 2.0 * math.pi)
        error = self.hinge_error_m * np.array([math.cos(bearing), math.sin(bearing), 0.0])
        hinge = true.hinge + error
        believed = dataclasses.replace(true, hinge=hinge, grasp_offset=true.position(0.0) - hinge)
        radial = true.grasp_offset.copy()
        radial[2] = 0.0
        self._offset = self.lateral_offset_m * radial / np.linalg.norm(radial)
        return believed

    def _angle_estimate(self, obs: dict[str, np.ndarray]) -> float:
        tool = np.asarray(obs["state"][:3], dtype=float) - self._offset
        return self._arc.angle_of(tool)

    def _plan_poses(self, angles: np.ndarray) -> np.ndarray:
        poses = self._arc.poses(angles)
        poses[:, :3] += self._offset
        return poses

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
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from safediff_core.arc import DoorArc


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

    The planner keeps a commanded phase (an angle on its arc) that advances at ``speed_m_s`` of arc
    length, but never more than ``max_lead_m`` ahead of where it estimates the door to be. The lead
    over the door is what the impedance controller turns into pulling force (``K * lead``), so a
    stiff door automatically gets a larger lead, and a door that stops (an unreachable pose, a
    jam) is not run away from.
    """

    horizon: int = 16
    """L: planned states per call (one per 0.1 s tick)."""
    speed_m_s: float = 0.12
    """Nominal speed of the grasp point along the arc. The arm's own inertia makes harmful force grow
    with speed even on the exact arc (about 1.4 N mean at 0.12 m/s, 2 N at 0.15 m/s)."""
    ramp_s: float = 1.0
    """The speed ramps up linearly over this time: a step start would jolt the arm."""
    max_lead_m: float = 0.03
    """Largest arc distance between the commanded phase and the estimated door position."""
    overshoot_deg: float = 5.0
    """Planned angles stop this far past the goal (the episode ends at the goal)."""
    control_hz: int = 10
    """Rate at which ``plan`` is called (one planned state per tick)."""

    def __post_init__(self) -> None:
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {self.horizon}")
        if self.speed_m_s <= 0 or self.max_lead_m <= 0:
            raise ValueError(f"speed_m_s and max_lead_m must be > 0, got {self.speed_m_s}, {self.max_lead_m}")


class _ArcFollower(abc.ABC):
    """Shared logic: plan ``horizon`` states ahead of an angle estimate along a believed arc."""

    def __init__(self, config: ArcFollowerConfig | None = None) -> None:
        self.config = config or ArcFollowerConfig()
        self.horizon = self.config.horizon
        self._arc: DoorArc | None = None
        self._limit = 0.0
        self._calls = 0
        self._phase: float | None = None

    @abc.abstractmethod
    def _believed_arc(self, context: PlannerContext) -> DoorArc:
        """The arc this planner thinks the handle moves on."""

    @abc.abstractmethod
    def _angle_estimate(self, obs: dict[str, np.ndarray]) -> float:
        """The door angle this planner thinks the door is at."""

    def reset(self, context: PlannerContext) -> None:
        self._arc = self._believed_arc(context)
        self._limit = context.goal_angle + math.radians(self.config.overshoot_deg)
        self._calls = 0
        self._phase: float | None = None

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if self._arc is None:
            raise RuntimeError("plan() before reset()")
        cfg = self.config
        dt = 1.0 / cfg.control_hz
        self._calls += 1
        ramp = min(1.0, self._calls * dt / cfg.ramp_s) if cfg.ramp_s > 0 else 1.0
        step = self._arc.arc_step(cfg.speed_m_s * dt)
        estimate = self._angle_estimate(obs)
        if self._phase is None:
            self._phase = estimate
        lead_limit = estimate + self._arc.arc_step(cfg.max_lead_m)
        self._phase = min(self._phase + ramp * step, lead_limit, self._limit)
        angles = self._phase + step * np.arange(self.horizon)
        return self._plan_poses(np.minimum(angles, self._limit))

    def _plan_poses(self, angles: np.ndarray) -> np.ndarray:
        return self._arc.poses(angles)


class OraclePlanner(_ArcFollower):
    """Privileged expert: the true arc, the true door angle. The reference for force safety."""

    def _believed_arc(self, context: PlannerContext) -> DoorArc:
        return context.arc

    def _angle_estimate(self, obs: dict[str, np.ndarray]) -> float:
        return float(obs["door_angle"])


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
            raise ValueError(f"hinge_error_m must be >= 0, got {hinge_error_m}")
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

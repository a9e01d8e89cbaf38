"""What the observation carries without learning: a planner that reads only the robot's own state.

The proprioceptive rule sees no image, no force and no history. It knows two task parameters a robot
is told before it reaches for a door, the hinge side and the goal angle, and one radius prior shared by
every door (the median arc radius of the training catalogue). At every plan it reads the tool's pose
and velocity from the 27-D state and rebuilds the door's arc around the tool:

* **tangent**: the tool is held on the handle, and the arm (3 kN/m) is far softer than the grasp, so
  the tool moves on the true arc and its horizontal velocity points along the true tangent. Before the
  tool moves (speed below ``min_speed_m_s``) the tangent comes from the tool's orientation instead:
  the robot grasps every handle the same way and the grasp turns with the door, so the tangent
  written in the tool frame is nearly one fixed vector per hinge side (:func:`tangent_in_tool`);
* **hinge**: the prior radius behind the tool, across the tangent, on the known hinge side;
* **door angle**: the tool's turn about the vertical since the grasp (the tool turns with the door).

Then it follows the same speed schedule as the oracle along that arc (:class:`ArcFollowerConfig`).
Because the arc is re-anchored on the tool at every plan, a wrong radius only bends the plan ahead
of the tool; with one planned state executed per plan that costs almost nothing, with several it
costs what the bend accumulates over the executed states. That is the point of the rule: it shows
how much of the learned planners' task the robot state alone already solves, and where it does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.policies.planners import ArcFollowerConfig, PlannerContext, _ArcFollower
from safediff_core.sim.arc import Z_AXIS, DoorArc
from safediff_core.sim.transforms import quat_conjugate, quat_from_axis_angle, quat_multiply, quat_to_matrix


def catalogue_radius_prior() -> float:
    """The median arc radius (m) of the seen catalogue doors at nominal scale: the one radius the
    proprioceptive rule assumes for every door, seen or unseen."""
    from safediff_core.sim.doors import CATALOGUE

    return float(np.median([spec.radius() for spec in CATALOGUE if spec.seen]))


def catalogue_tilt_prior() -> float:
    """The median angle (rad) between a closed door's panel and its arc's tangent at the grasp, over the
    seen catalogue: the handle stands off the panel (``depth``) at ``reach`` from the hinge along it, so
    the radius leans out of the panel by ``atan(depth / reach)`` (scale-free)."""
    from safediff_core.sim.doors import CATALOGUE

    tilts = []
    for spec in CATALOGUE:
        if spec.seen:
            depth, reach = spec.grasp_point()[:2]
            tilts.append(math.atan2(-depth, abs(reach)))
    return float(np.median(tilts))


def tangent_in_tool(axis_sign: float) -> np.ndarray:
    """The opening direction at the grasp written in the tool frame, for a door hinged on the side of
    ``axis_sign``: the robot grasps every handle with one orientation relative to the door
    (``sim.env``'s grasp convention), and in the door frame the grasp starts to move along -x, tilted
    towards the hinge by the catalogue's median :func:`catalogue_tilt_prior`."""
    from safediff_core.sim.env import GRASP_ANGULAR_OFFSET_RAD, GRASP_ORIENTATION

    tilt = catalogue_tilt_prior()
    in_door = np.array([-math.cos(tilt), -axis_sign * math.sin(tilt), 0.0])
    grasp_in_door = quat_multiply(GRASP_ORIENTATION, quat_from_axis_angle(Z_AXIS, GRASP_ANGULAR_OFFSET_RAD))
    return quat_to_matrix(grasp_in_door).T @ in_door


@dataclass(frozen=True)
class ProprioceptiveConfig:
    """The rule's two constants."""

    radius_m: float | None = None
    """Assumed hinge-to-handle radius for every door; ``None``: :func:`catalogue_radius_prior`."""
    min_speed_m_s: float = 0.02
    """Below this horizontal tool speed the velocity's direction is noise, and the tangent comes
    from the tool's orientation."""

    def __post_init__(self) -> None:
        if self.radius_m is not None and not 0.05 <= self.radius_m <= 2.0:
            raise ConfigError(f"ProprioceptiveConfig.radius_m must lie in [0.05, 2] m, got {self.radius_m}")
        if not self.min_speed_m_s > 0:
            raise ConfigError(f"ProprioceptiveConfig.min_speed_m_s must be > 0, got {self.min_speed_m_s}")


def turn_about_z(q: np.ndarray, q0: np.ndarray) -> float:
    """Angle (rad) of the rotation from orientation ``q0`` to ``q`` about world z (xyzw quaternions),
    the swing-twist decomposition's twist."""
    relative = quat_multiply(q, quat_conjugate(q0))
    return 2.0 * math.atan2(float(relative[2]), float(relative[3]))


class ProprioceptivePlanner(_ArcFollower):
    """The oracle's schedule on an arc rebuilt from the tool's pose and velocity at every plan."""

    def __init__(self, rule: ProprioceptiveConfig | None = None, config: ArcFollowerConfig | None = None) -> None:
        super().__init__(config)
        self.rule = rule or ProprioceptiveConfig()
        self.radius_m = self.rule.radius_m if self.rule.radius_m is not None else catalogue_radius_prior()
        self._axis_sign = 1.0
        self._start_quat: np.ndarray | None = None
        self._tangent_in_tool = np.zeros(3)

    def reset(self, context: PlannerContext) -> None:
        # Only the hinge side is read from the episode's geometry: a task parameter, not a measurement.
        self._axis_sign = float(context.arc.axis_sign)
        self._tangent_in_tool = tangent_in_tool(self._axis_sign)
        self._start_quat = None
        super().reset(context)

    def _believed_arc(self, context: PlannerContext) -> DoorArc:
        return context.arc  # replaced at the first plan, before any use

    def _angle_estimate(self, obs: dict[str, np.ndarray]) -> float:
        return self._axis_sign * turn_about_z(np.asarray(obs["state"][3:7], dtype=float), self._start_quat)

    def _tangent(self, state: np.ndarray) -> np.ndarray:
        """Unit horizontal tangent (opening direction) at the tool, from its velocity or orientation."""
        velocity = state[7:10].copy()
        velocity[2] = 0.0
        speed = float(np.linalg.norm(velocity))
        from_pose = quat_to_matrix(state[3:7]) @ self._tangent_in_tool
        from_pose[2] = 0.0
        from_pose /= np.linalg.norm(from_pose)
        if speed >= self.rule.min_speed_m_s and float(velocity @ from_pose) > 0.0:
            return velocity / speed
        return from_pose

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        state = np.asarray(obs["state"], dtype=float)
        tool, quat = state[:3], state[3:7]
        if self._start_quat is None:
            self._start_quat = quat.copy()
        tangent = self._tangent(state)
        inward = self._axis_sign * np.cross(Z_AXIS, tangent)
        hinge = tool + self.radius_m * inward
        angle = self._angle_estimate(obs)
        c, s = math.cos(-self._axis_sign * angle), math.sin(-self._axis_sign * angle)
        offset = tool - hinge
        offset0 = np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], 0.0])
        self._arc = DoorArc(hinge=hinge, axis_sign=self._axis_sign, grasp_offset=offset0, orientation0=self._start_quat)
        return super().plan(obs)

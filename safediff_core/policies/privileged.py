"""Planners that read what no robot measures: the push the simulator applies to the tool.

The oracle (``policies.planners``) already reads the true arc; these also read the push, once it has
begun. They are ceilings and labellers, never competitors: a learner cannot imitate what its inputs do
not carry (``policies.reactive`` holds the demonstrator whose correction the force window does carry).
"""

from __future__ import annotations

import numpy as np

from safediff_core.policies.planners import OraclePlanner, PlannerContext
from safediff_core.sim.arc import DoorArc
from safediff_core.sim.env import DoorOpeningEnv


def push_compensated(label: np.ndarray, env: DoorOpeningEnv, arc: DoorArc, angle: float) -> np.ndarray:
    """The oracle's plan with each state moved against the part of a tool push that would press the
    handle across its arc: by ``-P_harmful / K`` at the end of the tick the state is executed in (``K``
    the episode's Cartesian stiffness), so that the arm's spring cancels the push where the grasp
    would otherwise take it as harmful force. Only a push that has begun by now is compensated: one the
    observation has felt, which a planner could answer; a push yet to come is not foreseen. A planner
    that sees the push only through the force it causes must learn this offset from the force history:
    implicit calibration under disturbance."""
    tangent = arc.tangent(angle)
    out = label.copy()
    hz, k = env.config.control_hz, float(env.params.ee_stiffness)
    now = env.tick / hz
    for j in range(len(label)):
        push = env.privileged_tool_push((env.tick + j + 1) / hz, begun_by=now)
        harmful = push - float(push @ tangent) * tangent
        out[j, :3] -= harmful / k
    return out


class PushCompensatingOracle:
    """The oracle whose plans compensate each tool push once it has begun (:func:`push_compensated`):
    what a planner that felt the push at 10 Hz and answered it perfectly could reach."""

    def __init__(self, env: DoorOpeningEnv) -> None:
        self._oracle, self._env = OraclePlanner(), env
        self.horizon = self._oracle.horizon

    def reset(self, context: PlannerContext) -> None:
        self._oracle.reset(context)

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        env = self._env
        return push_compensated(self._oracle.plan(obs), env, env.arc, env.privileged_door_angle())

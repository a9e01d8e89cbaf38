"""The force-reactive oracle: the oracle's safe plan plus a relief that the robot's own readings determine.

Behaviour cloning learns the conditional mean of the labels given the inputs. A label that moves with
something the inputs do not carry (the push the simulator applies, which the compensating oracle reads)
is unpredictable to the learner, and a force input then has nothing to learn. This planner's correction
is a fixed law of the observation alone, the robot state and the force window a learned planner sees:

    relief = -(gain / K) * sum_k (1 - leak)^k * (F(t - k) . n) n,     k = 0 .. K_window - 1,

with ``F(t - k)`` the force readings of the window (newest ``k = 0``), ``K`` the arm's nominal
impedance stiffness (what turns a target offset into force), and ``n`` the horizontal direction across
the arc, perpendicular to the tool's horizontal velocity (the held tool moves along the handle's arc, so
its velocity is the arc's tangent; ``sim.arc``). Below ``min_speed_m_s`` the tangent is unknown and the
relief is zero: at rest the pull along the arc is what starts the door, and relieving it would stall it.
The relief is capped at ``max_offset_m`` and added to every planned position.

The same law answers everything the window shows: the demonstrator's own perturbation cycles (the
grasp pressed across the arc) and a push on the arm alike, because it never asks which one it was. It
remembers nothing outside the window, so its labels are a function of what the learner is given: a
positive control for force-conditioned imitation. The oracle's part is still privileged (the true arc
and door angle), as every demonstrator's labels here are; what is new is only that the correction the
force asks for can be read from the force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.policies.planners import ArcFollowerConfig, OraclePlanner
from safediff_core.sim.arc import Z_AXIS
from safediff_core.sim.stiffness import PAPER_ARM_STIFFNESS

TOOL_VELOCITY = slice(7, 10)
"""Where the tool's linear velocity lies in the 27-D robot state (position 3, orientation 4, twist 6, ...)."""


@dataclass(frozen=True)
class ReliefLaw:
    """The relief of the module docstring; its gains are chosen on ``val`` (``studies.reactive_gate``)."""

    gain: float = 0.5
    """Fraction of the window's weighted harmful displacement ``F / K`` relieved."""
    leak: float = 0.5
    """Per-reading decay of the window's weights, ``(1 - leak)^k`` for the reading ``k`` ticks old. The
    defaults are the gate's choice on ``val`` (``benchmarks/results/reactive_gate.md``)."""
    stiffness_n_m: float = PAPER_ARM_STIFFNESS
    """K: the arm's nominal impedance stiffness (a robot knows its own controller's gain)."""
    max_offset_m: float = 0.04
    """Largest relief."""
    min_speed_m_s: float = 0.005
    """Horizontal tool speed below which the arc's tangent is unknown and the relief is zero."""

    def __post_init__(self) -> None:
        if not 0 < self.gain <= 2 or not 0 <= self.leak < 1:
            raise ConfigError(f"ReliefLaw needs 0 < gain <= 2 and 0 <= leak < 1, got {self.gain}, {self.leak}")
        if self.stiffness_n_m <= 0 or self.max_offset_m <= 0 or self.min_speed_m_s <= 0:
            raise ConfigError("ReliefLaw's stiffness, max_offset_m and min_speed_m_s must be > 0")

    def window_weights(self, history: int) -> np.ndarray:
        """The weight of each of ``history`` readings, oldest first: ``(1 - leak)^k`` for the reading
        ``k`` ticks old (the newest weighs 1)."""
        return (1.0 - self.leak) ** np.arange(history)[::-1]

    def slope_mm_per_n(self, profile: np.ndarray) -> float:
        """How far the relief moves (mm, signed along the force) per newton of force added across the arc
        along ``profile`` (weights per reading, oldest first), below the cap: a learner that learned
        this law shows this force sensitivity (``studies.force_use``)."""
        profile = np.asarray(profile, dtype=np.float64)
        return -1e3 * self.gain / self.stiffness_n_m * float(self.window_weights(len(profile)) @ profile)

    def across_arc(self, state: np.ndarray) -> np.ndarray | None:
        """The horizontal unit vector across the arc, from the tool's velocity; ``None`` when too slow."""
        velocity = np.asarray(state[TOOL_VELOCITY], dtype=np.float64).copy()
        velocity[2] = 0.0
        speed = float(np.linalg.norm(velocity))
        if speed < self.min_speed_m_s:
            return None
        return np.cross(Z_AXIS, velocity / speed)

    def relief(self, state: np.ndarray, force_history: np.ndarray) -> np.ndarray:
        """The position offset (3,) this law gives the observation (``state`` (27,), ``force_history``
        (K, 3), oldest first)."""
        normal = self.across_arc(state)
        if normal is None:
            return np.zeros(3)
        forces = np.asarray(force_history, dtype=np.float64)
        across = float(self.window_weights(len(forces)) @ (forces @ normal))
        relief = -(self.gain / self.stiffness_n_m) * across * normal
        norm = float(np.linalg.norm(relief))
        return relief if norm <= self.max_offset_m else relief * (self.max_offset_m / norm)


class ForceReactiveOracle(OraclePlanner):
    """The oracle's plan with :class:`ReliefLaw`'s relief of the current observation added to every state."""

    def __init__(self, config: ArcFollowerConfig | None = None, law: ReliefLaw | None = None) -> None:
        super().__init__(config)
        self.law = law or ReliefLaw()

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        plan = super().plan(obs)
        plan[:, :3] += self.law.relief(obs["state"], obs["force_history"])
        return plan

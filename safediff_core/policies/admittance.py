"""The classical answer without learning: adapt the arc online and give way to the harmful force.

In the spirit of the adaptive door-opening controllers of Karayiannidis et al. (IROS 2012, T-RO
2016): the robot starts from the same noisy hinge estimate as :class:`GeometricPlanner`, and
then uses what it measures:

1. **Arc re-estimation.** The handle is held, so the tool positions actually travelled lie on the
   true arc. Once the tool has moved ``min_travel_m``, a circle is fitted to them in the horizontal
   plane (algebraic least squares, regularised towards the prior hinge, because a short arc barely
   constrains its centre), and the believed arc turns about the fitted hinge.
2. **Admittance.** The harmful part of the measured handle force (orthogonal to the believed
   tangent) says which way the target presses against the handle's constraint; the planner shifts
   its targets against it, ``offset <- (1 - leak) * offset - gain * F_harmful / K`` per call (an
   integral admittance: at ``gain`` = 1 one call would cancel a static error at stiffness ``K``;
   we use less for stability: the 10 Hz loop answers a force one tick after it is read). It reads
   only the newest reading of the force history; the integral is its memory.

It needs no training. The force reading is the force the robot applies to the handle (a target
1 cm above the handle reads about +30 N in z), so the relief moves against it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.policies.planners import ArcFollowerConfig, GeometricPlanner, PlannerContext
from safediff_core.sim.arc import DoorArc


@dataclass(frozen=True)
class AdmittanceConfig:
    """Gains of the adaptive planner, chosen on 24 ``val`` scenarios (never on test), 3 cm hinge error;
    the defaults against admittance alone, the fit alone and neither are in
    ``benchmarks/results/design_decisions.md`` ("Admittance gains")."""

    gain: float = 0.5
    """Fraction of the measured harmful displacement ``F_harmful / K`` relieved per call."""
    leak: float = 0.02
    """Per-call decay of the accumulated offset, so that an old correction does not outlive its cause."""
    stiffness_n_m: float = 3000.0
    """The controller's nominal Cartesian stiffness K (what turns a target offset into force)."""
    max_offset_m: float = 0.04
    """Largest accumulated admittance offset."""
    min_travel_m: float = 0.03
    """Arc travelled before the first circle fit."""
    prior_weight: float = 1e-3
    """Weight of the prior hinge in the circle fit, relative to one travelled point. Along the radial
    direction a short arc hardly constrains its centre (the radius absorbs the shift), so the prior
    keeps early fits sane; weaker priors (1e-5, 0) let the first few centimetres swing the arc."""

    def __post_init__(self) -> None:
        if not 0 <= self.gain <= 1 or not 0 <= self.leak < 1:
            raise ConfigError(f"need 0 <= gain <= 1 and 0 <= leak < 1, got {self.gain}, {self.leak}")
        if self.stiffness_n_m <= 0 or self.max_offset_m < 0 or self.min_travel_m <= 0 or self.prior_weight < 0:
            raise ConfigError("stiffness must be > 0, max_offset_m and prior_weight >= 0, min_travel_m > 0")


def fit_hinge(points: np.ndarray, prior: np.ndarray, prior_weight: float) -> np.ndarray:
    """Centre (x, y) of the circle through ``points`` (N, 2), regularised towards ``prior`` (2,).

    Kasa's algebraic fit, ``|p|^2 = 2 p . c + k`` (linear in ``c`` and ``k = r^2 - |c|^2``), with
    ``prior_weight`` rows pulling ``c`` to the prior. Rows are scaled by the arc's radius so that
    one row's residual is in metres, comparable with the prior rows.
    """
    scale = max(float(np.linalg.norm(points[0] - prior)), 1e-3)
    rows = np.hstack([2.0 * points, np.ones((len(points), 1))]) / (2.0 * scale)
    rhs = (points**2).sum(axis=1) / (2.0 * scale)
    w = math.sqrt(prior_weight * len(points))
    rows = np.vstack([rows, w * np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])])
    rhs = np.concatenate([rhs, w * prior])
    solution, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    return solution[:2]


class AdmittancePlanner(GeometricPlanner):
    """Geometric planner + online hinge re-estimation + integral admittance on the harmful force."""

    def __init__(
        self,
        hinge_error_m: float = 0.03,
        lateral_offset_m: float = 0.0,
        admittance: AdmittanceConfig | None = None,
        config: ArcFollowerConfig | None = None,
    ) -> None:
        super().__init__(hinge_error_m, lateral_offset_m, config)
        self.admittance = admittance or AdmittanceConfig()
        self._prior_hinge = np.zeros(2)
        self._start = np.zeros(3)
        self._travelled: list[np.ndarray] = []
        self._relief = np.zeros(3)

    def _believed_arc(self, context: PlannerContext) -> DoorArc:
        arc = super()._believed_arc(context)
        self._prior_hinge = arc.hinge[:2].copy()
        self._start = arc.position(0.0)
        self._travelled = []
        self._relief = np.zeros(3)
        return arc

    def _refit(self) -> None:
        points = np.asarray(self._travelled)[:, :2]
        if np.linalg.norm(points[-1] - points[0]) < self.admittance.min_travel_m:
            return
        hinge_xy = fit_hinge(points, self._prior_hinge, self.admittance.prior_weight)
        hinge = np.array([hinge_xy[0], hinge_xy[1], self._arc.hinge[2]])
        self._arc = dataclasses.replace(self._arc, hinge=hinge, grasp_offset=self._start - hinge)

    def _relieve(self, force: np.ndarray, angle: float) -> None:
        cfg = self.admittance
        tangent = self._arc.tangent(angle)
        harmful = force - float(force @ tangent) * tangent
        relief = (1.0 - cfg.leak) * self._relief - cfg.gain * harmful / cfg.stiffness_n_m
        relief -= float(relief @ tangent) * tangent  # give way only across the arc, never along it
        norm = float(np.linalg.norm(relief))
        self._relief = relief if norm <= cfg.max_offset_m else relief * (cfg.max_offset_m / norm)

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if self._arc is None:
            raise RuntimeError("plan() before reset()")
        tool = np.asarray(obs["state"][:3], dtype=float) - self._offset
        self._travelled.append(tool)
        self._refit()
        self._relieve(np.asarray(obs["force_history"][-1], dtype=float), self._arc.angle_of(tool))
        return super().plan(obs)

    def _plan_poses(self, angles: np.ndarray) -> np.ndarray:
        poses = super()._plan_poses(angles)
        poses[:, :3] += self._relief
        return poses

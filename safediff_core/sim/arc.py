"""The analytic handle arc: where a safe end effector must be at every door angle.

A door is a rigid body on a vertical hinge, so the grasp point moves on a horizontal circle about the
hinge axis and the tool's orientation turns with the door. ``DoorArc`` holds that geometry and gives
the *safe* pose at any door angle, the arc's unit tangent (which splits a force into its effective
and harmful parts) and the inverse map from a point to the angle it implies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from safediff_core.sim.transforms import quat_from_axis_angle, quat_multiply

Z_AXIS = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class DoorArc:
    """Circle of the grasp point about the hinge, plus the tool orientation that turns with it.

    Angles are the hinge joint coordinate ``q`` (rad, positive = opening). ``axis_sign`` is the z
    component of the hinge axis in the world, so the door at ``q`` is rotated by ``axis_sign * q``
    about world ``+z``.
    """

    hinge: np.ndarray
    """A point on the hinge axis (world, m), at the grasp point's height."""
    axis_sign: float
    """+1 or -1: the world z component of the hinge axis."""
    grasp_offset: np.ndarray
    """Vector from ``hinge`` to the grasp point at ``q = 0`` (world, m)."""
    orientation0: np.ndarray
    """Tool orientation (x, y, z, w) at ``q = 0``."""

    @property
    def radius(self) -> float:
        """Horizontal distance from the hinge axis to the grasp point."""
        return float(np.linalg.norm(self.grasp_offset[:2]))

    def _rotation(self, angle: float) -> np.ndarray:
        c, s = np.cos(self.axis_sign * angle), np.sin(self.axis_sign * angle)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def position(self, angle: float) -> np.ndarray:
        """Grasp point (world) with the door at ``angle``."""
        return self.hinge + self._rotation(angle) @ self.grasp_offset

    def tangent(self, angle: float) -> np.ndarray:
        """Unit tangent of the arc at ``angle``, pointing in the opening direction."""
        return np.array([*self.tangent_xy(angle), 0.0])

    @cached_property
    def _offset_xy(self) -> tuple[float, float]:
        """``grasp_offset``'s x and y as Python floats, read once: indexing the array costs more than
        the tangent's arithmetic, and the 500 Hz loop asks for the tangent at every substep."""
        return float(self.grasp_offset[0]), float(self.grasp_offset[1])

    def tangent_xy(self, angle: float) -> tuple[float, float]:
        """The tangent's x and y components (its z is 0) as floats: the 500 Hz force split uses them.

        ``axis_sign * (z x radial) / |radial|``, written out in scalars.
        """
        c, s = math.cos(self.axis_sign * angle), math.sin(self.axis_sign * angle)
        gx, gy = self._offset_xy
        rx, ry = c * gx - s * gy, s * gx + c * gy
        norm = math.hypot(rx, ry)
        return -self.axis_sign * ry / norm, self.axis_sign * rx / norm

    def orientation(self, angle: float) -> np.ndarray:
        """Safe tool orientation at ``angle``: the grasp orientation turned with the door."""
        return quat_multiply(quat_from_axis_angle(Z_AXIS, self.axis_sign * angle), self.orientation0)

    def pose(self, angle: float) -> np.ndarray:
        """Safe 7-D tool pose (position 3 + quaternion xyzw 4) at ``angle``."""
        return np.concatenate([self.position(angle), self.orientation(angle)])

    def poses(self, angles: np.ndarray) -> np.ndarray:
        """Safe poses at several angles, shape ``(L, 7)``."""
        return np.stack([self.pose(float(a)) for a in np.asarray(angles)])

    def angle_of(self, point: np.ndarray) -> float:
        """Door angle implied by a point's bearing about the hinge (its height is ignored)."""
        a = self.grasp_offset[:2]
        b = np.asarray(point)[:2] - self.hinge[:2]
        bearing = np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b)
        return float(self.axis_sign * bearing)

    def arc_step(self, arc_length: float) -> float:
        """Door angle (rad) that moves the grasp point by ``arc_length`` metres along the arc."""
        return arc_length / self.radius


def decompose_force(force, tangent) -> tuple[float, float]:
    """Split a handle force into (effective, harmful) parts.

    effective = F . t (signed: positive pulls the door open), harmful = |F - (F . t) t|, with ``t``
    the unit arc tangent at the door's *actual* angle. The harmful part does no work on the door; it
    only strains handle, hinge and arm, which is what the paper's force safety is about. Any
    3-sequences (tuples in the 500 Hz loop, arrays elsewhere); plain float arithmetic.
    """
    fx, fy, fz = force
    tx, ty, tz = tangent
    effective = float(fx * tx + fy * ty + fz * tz)
    hx, hy, hz = fx - effective * tx, fy - effective * ty, fz - effective * tz
    return effective, math.sqrt(hx * hx + hy * hy + hz * hz)

"""Cartesian impedance control of the iiwa14's tool point, run at the physics rate (500 Hz).

``tau = J^T [K e - D xdot ; Ko e_o - Do w] + g(q) + c(q, qd) + N^T (Kn (q0 - q) - Dn qd)``

The translational stiffness ``K`` is what turns a planning error into a force: a target 1 cm off the
handle's arc pushes the handle with about ``K * 0.01 = 30 N``. That is the mechanism the whole paper is
about, so this controller has to be genuinely compliant; a position-controlled arm (IK +
``POSITION_CONTROL``) would instead produce hundreds of newtons for a 3 cm error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from safediff_core.errors import ConfigError
from safediff_core.sim.transforms import rotation_vector_between
from safediff_core.utils.compiled import Precompiled

IIWA14_TORQUE_LIMITS = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])
"""Joint torque limits of the KUKA LBR iiwa 14 R820 (N m)."""


@dataclass(frozen=True)
class ImpedanceGains:
    """Gains of the Cartesian impedance law; defaults are the paper's means."""

    stiffness: float = 3000.0
    """Translational stiffness K, N/m."""
    damping: float = 100.0
    """Translational damping D, N s/m."""
    rot_stiffness: float = 50.0
    """Rotational stiffness Ko, N m/rad."""
    rot_damping: float = 0.1
    """Rotational damping Do, N m s/rad: small because link 7 spins about the tool axis with ~6e-4 kg m^2."""
    nullspace_stiffness: float = 5.0
    """Posture stiffness Kn in the Jacobian's null space, N m/rad."""
    nullspace_damping: float = 0.05
    """Posture damping Dn, N m s/rad. Explicit damping on joint 7 (6e-4 kg m^2) is unstable once
    Dn * dt / I > 2, i.e. above about 0.6 at 500 Hz; 1.0 makes the wrist chatter at the Nyquist rate."""

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping", "rot_stiffness", "rot_damping"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"ImpedanceGains.{name} must be > 0, got {getattr(self, name)}")


class ImpedanceController:
    """The impedance law of one episode: gains, rest posture and tool offset bound once.

    :meth:`torques` runs at 500 Hz. Written with numpy it cost ~18 us per call, nearly all of it the
    per-call overhead of some twenty numpy operations on 6- and 7-vectors; compiled with numba
    (:func:`_impedance_law`) the whole law takes ~2 us, so an environment step costs little more
    than its PyBullet calls. ``tests/unit/test_physics.py`` checks the compiled law against
    the formula written with numpy, ``tests/unit/test_golden.py`` that episodes are unchanged.
    """

    def __init__(
        self,
        gains: ImpedanceGains,
        rest_posture: np.ndarray,
        tool_offset_m: float,
        torque_limits: np.ndarray = IIWA14_TORQUE_LIMITS,
    ) -> None:
        self._params = np.array(
            [
                gains.stiffness,
                gains.damping,
                gains.rot_stiffness,
                gains.rot_damping,
                gains.nullspace_stiffness,
                gains.nullspace_damping,
                tool_offset_m,
            ],
            dtype=float,
        )
        self._rest = np.asarray(rest_posture, dtype=float).copy()
        self._limits = np.asarray(torque_limits, dtype=float).copy()
        self._law = Precompiled(_impedance_law, self._params, self._rest, self._limits)
        """:func:`_impedance_law` with this controller's constants, called past numba's type dispatch."""

    def torques(
        self,
        jacobian_linear: tuple,
        jacobian_angular: tuple,
        link_pos: tuple[float, float, float],
        link_quat: tuple[float, float, float, float],
        q: tuple[float, ...],
        qd: tuple[float, ...],
        target: tuple[float, ...],
        bias_torques: tuple[float, ...],
    ) -> np.ndarray | None:
        """Joint torques within the limits, or ``None`` if the law produced a non-finite value.

        Arguments as PyBullet gives them, as tuples: the two 3x7 halves of the tool point's
        Jacobian (``calculateJacobian``), the flange link's world pose (``getLinkState`` [4], [5]),
        joint positions and velocities, the 7-D target pose (position, quaternion xyzw) and the
        gravity plus Coriolis torques (``calculateInverseDynamics``).
        """
        tau, finite = self._law(
            jacobian_linear, jacobian_angular, link_pos, link_quat, q, qd, target, bias_torques
        )  # fmt: skip
        return tau if finite else None


_rotation_vector = njit(cache=True)(rotation_vector_between)
"""The same function compiled, for use inside :func:`_impedance_law`."""


@njit(cache=True)
def _impedance_law(lin, ang, link_pos, link_quat, q, qd, target, bias, params, rest, limits):
    """``tau = J^T (wrench - (J J^T + 1e-6 I)^-1 J t) + t + bias`` with the posture torques
    ``t = Kn (q0 - q) - Dn qd``, clipped to the limits; returns ``(tau, finite)``.

    The wrench is ``[K (p* - p) - D v ; Ko e_o - Do w]`` at the tool point ``p`` (the flange origin
    plus ``tool_offset`` along its z axis). The posture term is projected into the Jacobian's null
    space, ``N^T t = t - J^T (J J^T)^-1 J t``, so that it does not move the tool; the 6x6 system is
    symmetric positive definite and solved by Cholesky.
    """
    k, d, k_rot, d_rot, k_null, d_null, tool_offset = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
        params[6],
    )
    x, y, z, w = link_quat
    tool = (
        link_pos[0] + tool_offset * 2.0 * (x * z + y * w),
        link_pos[1] + tool_offset * 2.0 * (y * z - x * w),
        link_pos[2] + tool_offset * (1.0 - 2.0 * (x * x + y * y)),
    )
    jac = np.empty((6, 7))
    for i in range(3):
        for j in range(7):
            jac[i, j] = lin[i][j]
            jac[i + 3, j] = ang[i][j]
    twist = np.zeros(6)
    for i in range(6):
        for j in range(7):
            twist[i] += jac[i, j] * qd[j]
    rot_error = _rotation_vector(target[3:], link_quat)
    wrench = np.empty(6)
    for i in range(3):
        wrench[i] = k * (target[i] - tool[i]) - d * twist[i]
        wrench[i + 3] = k_rot * rot_error[i] - d_rot * twist[i + 3]
    posture = np.empty(7)
    for j in range(7):
        posture[j] = k_null * (rest[j] - q[j]) - d_null * qd[j]
    # Cholesky factor of A = J J^T + 1e-6 I, then A c = J t by forward and back substitution.
    chol = np.zeros((6, 6))
    for i in range(6):
        for m in range(i + 1):
            a = 1e-6 if i == m else 0.0
            for j in range(7):
                a += jac[i, j] * jac[m, j]
            for r in range(m):
                a -= chol[i, r] * chol[m, r]
            chol[i, m] = math.sqrt(a) if i == m else a / chol[m, m]
    correction = np.empty(6)
    for i in range(6):
        b = 0.0
        for j in range(7):
            b += jac[i, j] * posture[j]
        for r in range(i):
            b -= chol[i, r] * correction[r]
        correction[i] = b / chol[i, i]
    for i in range(5, -1, -1):
        b = correction[i]
        for r in range(i + 1, 6):
            b -= chol[r, i] * correction[r]
        correction[i] = b / chol[i, i]
    tau = np.empty(7)
    total = 0.0
    for j in range(7):
        t = posture[j] + bias[j]
        for i in range(6):
            t += jac[i, j] * (wrench[i] - correction[i])
        total += t
        tau[j] = min(max(t, -limits[j]), limits[j])
    return tau, math.isfinite(total)

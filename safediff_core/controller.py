"""Cartesian impedance control of the iiwa14's tool point, run at the physics rate (500 Hz).

``tau = J^T [K e - D xdot ; Ko e_o - Do w] + g(q) + c(q, qd) + N^T (Kn (q0 - q) - Dn qd)``

The translational stiffness ``K`` is what turns a planning error into a force: a target 1 cm off the
handle's arc pushes the handle with about ``K * 0.01 = 30 N``. That is the mechanism the whole paper is
about, so this controller has to be genuinely compliant; a position-controlled arm (IK +
``POSITION_CONTROL``) would instead produce hundreds of newtons for a 3 cm error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safediff_core.transforms import orientation_error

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
                raise ValueError(f"ImpedanceGains.{name} must be > 0, got {getattr(self, name)}")


_EPS6 = 1e-6 * np.eye(6)


def impedance_torques(
    gains: ImpedanceGains,
    jacobian: np.ndarray,
    tool_pos: np.ndarray,
    tool_quat: np.ndarray,
    qd: np.ndarray,
    target_pos: np.ndarray,
    target_quat: np.ndarray,
    posture_error: np.ndarray,
    bias_torques: np.ndarray,
) -> np.ndarray:
    """Joint torques of the impedance law (before clipping).

    ``jacobian`` is the 6x7 geometric Jacobian of the tool point (linear rows first); ``bias_torques``
    are gravity plus Coriolis, ``posture_error = q0 - q``. Written for the 500 Hz loop: few numpy
    calls, since each costs about a microsecond whatever its size.
    """
    twist = jacobian @ qd  # (6,) linear then angular velocity of the tool
    wrench = np.concatenate(
        (
            gains.stiffness * (target_pos - tool_pos) - gains.damping * twist[:3],
            gains.rot_stiffness * orientation_error(target_quat, tool_quat) - gains.rot_damping * twist[3:],
        )
    )
    # Posture torques projected into the Jacobian's null space with the damped pseudo-inverse,
    # N^T t = t - J^T (J J^T)^-1 J t, so that they do not move the tool.
    posture = gains.nullspace_stiffness * posture_error - gains.nullspace_damping * qd
    correction = np.linalg.solve(jacobian @ jacobian.T + _EPS6, jacobian @ posture)  # (6,)
    return jacobian.T @ (wrench - correction) + posture + bias_torques

"""The compliant grasp: a spring-damper between the tool point and the handle's grasp point.

A real gripper holds a handle through compliant fingers and pads, so under load the tool sits a few
millimetres off the handle, and the force it feels says where the handle is. The rigid alternative
(a ``JOINT_POINT2POINT`` constraint, ``EnvConfig.grasp_stiffness = None``) keeps the tool exactly on
the handle's arc, so the robot state alone says where the safe states are and the force carries no
extra information: tactile calibration has nothing to learn.

The force on the handle, applied at 500 Hz as equal and opposite external forces on the handle and
on the tool point (orientation is left free, as with the point constraint)::

    F = K_g (p_tool - p_handle) + D_g (v_tool - v_handle)

with ``p_handle`` the grasp point on the door at its current angle (``DoorArc.position``) and
``v_tool = J_lin qd``. In series with the impedance controller's stiffness ``K`` the arm pushes the
handle with ``K K_g / (K + K_g)`` per metre of command error, and the tool gives way by
``K / (K + K_g)`` of that error.
"""

from __future__ import annotations

import math

from numba import njit

from safediff_core.utils.compiled import Precompiled


@njit(cache=True)
def grasp_spring(link_pos, link_quat, tool_z, lin, qd, hinge, grasp_offset, axis_sign, k, d, door_q, door_qd):
    """Force on the handle (fx, fy, fz), the tool point and the handle point (world, as 3-tuples).

    ``link_pos``/``link_quat``: link 7's frame (``getLinkState`` [4], [5]); ``tool_z``: the tool point
    on that frame's z axis; ``lin``: the tool point's 3x7 linear Jacobian; ``qd``: joint speeds;
    ``hinge``, ``grasp_offset``, ``axis_sign``: the door's :class:`~safediff_core.sim.arc.DoorArc`;
    ``k``/``d``: the grasp's stiffness and damping; ``door_q``/``door_qd``: hinge angle and speed.
    """
    x, y, z, w = link_quat
    tx = link_pos[0] + tool_z * 2.0 * (x * z + w * y)
    ty = link_pos[1] + tool_z * 2.0 * (y * z - w * x)
    tz = link_pos[2] + tool_z * (1.0 - 2.0 * (x * x + y * y))
    vx = vy = vz = 0.0
    for j in range(7):
        vx += lin[0][j] * qd[j]
        vy += lin[1][j] * qd[j]
        vz += lin[2][j] * qd[j]
    c, s = math.cos(axis_sign * door_q), math.sin(axis_sign * door_q)
    rx = c * grasp_offset[0] - s * grasp_offset[1]
    ry = s * grasp_offset[0] + c * grasp_offset[1]
    hx, hy, hz = hinge[0] + rx, hinge[1] + ry, hinge[2] + grasp_offset[2]
    spin = axis_sign * door_qd  # the handle moves as (spin z) x (handle - hinge)
    fx = k * (tx - hx) + d * (vx + spin * ry)
    fy = k * (ty - hy) + d * (vy - spin * rx)
    fz = k * (tz - hz) + d * vz
    return (fx, fy, fz), (tx, ty, tz), (hx, hy, hz)


GRASP_SPRING = Precompiled(grasp_spring)
""":func:`grasp_spring` without the dispatcher's per-call type resolution, for the 500 Hz loop."""

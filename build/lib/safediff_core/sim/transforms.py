"""Small rigid-body helpers on plain numpy arrays.

Quaternions follow PyBullet's convention everywhere in safediff: ``(x, y, z, w)``. The helpers are
hand-written (not scipy) because they run inside the 500 Hz control loop, where scipy's
``Rotation`` object construction costs more than the arithmetic itself.
"""

from __future__ import annotations

import math

import numpy as np


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of ``(x, y, z, w)`` quaternions; arrays (..., 4) broadcast."""
    a, b = np.asarray(a), np.asarray(b)
    ax, ay, az, aw = (a[..., i] for i in range(4))
    bx, by, bz, bw = (b[..., i] for i in range(4))
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion (arrays (..., 4) too)."""
    return np.asarray(q) * np.array([-1.0, -1.0, -1.0, 1.0])


def quat_from_axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Unit quaternion rotating by ``angle`` (rad) about ``axis`` (need not be normalised)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    half = 0.5 * angle
    return np.concatenate([axis * np.sin(half), [np.cos(half)]])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_vector_between(target, current) -> tuple[float, float, float]:
    """Rotation vector (axis * angle, rad, world frame) that turns ``current`` into ``target``.

    Takes the short way round, so the impedance controller never spins the wrist by 2 pi - e.
    Plain floats in and out (tuples, lists or arrays of 4), so that numba can compile the same
    function into the 500 Hz impedance law (``controller._rotation_vector``).
    """
    ax, ay, az, aw = target
    bx, by, bz, bw = -current[0], -current[1], -current[2], current[3]
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    w = aw * bw - ax * bx - ay * by - az * bz
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    scale = 2.0 if s < 1e-12 else 2.0 * math.atan2(s, w) / s
    return x * scale, y * scale, z * scale


def orientation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """:func:`rotation_vector_between` as an array."""
    return np.array(rotation_vector_between(target, current))


def quat_slerp(a: np.ndarray, b: np.ndarray, fraction: float | np.ndarray) -> np.ndarray:
    """Spherical interpolation between unit quaternions (short arc).

    ``fraction`` may be an array of shape ``(n,)``: then the result is ``(n, 4)``, one quaternion per
    fraction, in one pass (the environment interpolates a whole control tick's 50 targets at once).
    """
    f = np.asarray(fraction, dtype=float)[..., None]
    dot = float(np.dot(a, b))
    if dot < 0.0:
        b = -b
        dot = -dot
    if dot > 0.9995:
        out = a + f * (b - a)
        return out / np.linalg.norm(out, axis=-1, keepdims=True)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    return (np.sin((1 - f) * theta) * a + np.sin(f * theta) * b) / np.sin(theta)


def canonical_hemisphere(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Return ``q`` or ``-q`` (the same rotation), whichever lies on ``reference``'s hemisphere.

    Learning targets must not jump between ``q`` and ``-q``; we keep every quaternion of an episode on
    the hemisphere of the episode's first one.
    """
    return q if float(np.dot(q, reference)) >= 0.0 else -q

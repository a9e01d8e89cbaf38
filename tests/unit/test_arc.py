"""The analytic arc and the force decomposition."""

from __future__ import annotations

import numpy as np
import pytest

from safediff_core.sim.arc import DoorArc, decompose_force
from safediff_core.sim.transforms import (
    orientation_error,
    quat_from_axis_angle,
    quat_multiply,
    quat_slerp,
    quat_to_matrix,
)


@pytest.fixture(params=[1.0, -1.0], ids=["right_hinge", "left_hinge"])
def arc(request):
    sign = request.param
    return DoorArc(
        hinge=np.array([0.9, -sign * 0.45, 0.5]),
        axis_sign=sign,
        grasp_offset=np.array([-0.08, sign * 0.44, 0.0]),
        orientation0=quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi / 2),
    )


def test_arc_keeps_radius_and_opens_towards_robot(arc):
    for angle in np.radians([0, 15, 40]):
        assert np.linalg.norm(arc.position(angle)[:2] - arc.hinge[:2]) == pytest.approx(arc.radius)
    assert arc.position(np.radians(30))[0] < arc.position(0.0)[0], "opening pulls the handle towards the robot"


def test_tangent_is_the_derivative_of_position(arc):
    angle, h = 0.3, 1e-6
    numeric = (arc.position(angle + h) - arc.position(angle - h)) / (2 * h)
    assert np.allclose(arc.tangent(angle), numeric / np.linalg.norm(numeric), atol=1e-6)


def test_angle_of_inverts_position(arc):
    for angle in (-0.2, 0.0, 0.5, 1.0):
        assert arc.angle_of(arc.position(angle)) == pytest.approx(angle)


def test_orientation_turns_with_the_door(arc):
    angle = 0.4
    turned = quat_to_matrix(arc.orientation(angle)) @ quat_to_matrix(arc.orientation(0.0)).T
    assert np.allclose(turned @ (arc.position(0.0) - arc.hinge), arc.position(angle) - arc.hinge)


def test_decompose_force():
    tangent = np.array([1.0, 0.0, 0.0])
    effective, harmful = decompose_force(np.array([3.0, 4.0, 0.0]), tangent)
    assert (effective, harmful) == pytest.approx((3.0, 4.0))
    effective, harmful = decompose_force(np.array([-2.0, 0.0, 0.0]), tangent)
    assert (effective, harmful) == pytest.approx((-2.0, 0.0))


def test_quaternion_helpers():
    a = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.3)
    b = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.5)
    assert np.allclose(orientation_error(b, a), [0.0, 0.0, 0.2])
    assert np.allclose(orientation_error(a, -a), 0.0), "q and -q are the same rotation"
    assert np.allclose(quat_multiply(a, a), quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.6))
    assert np.allclose(quat_slerp(a, b, 0.5), quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.4))

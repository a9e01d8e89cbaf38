"""The arm and the grasp as two springs in series, and the arm's stiffness as a task setting.

The impedance controller pulls the tool towards its target with the arm's stiffness K_a; the
compliant grasp holds the tool on the handle with K_g. A target ``e`` off the handle's true arc
stretches both, and the handle feels ``F = K_s e`` with ``K_s = K_a K_g / (K_a + K_g)``: the arm takes
``K_g / (K_a + K_g)`` of the error as its own stretch (invisible to the robot state), the grasp the
rest (the tool's own displacement off the arc). The paper's K_a ~ N(3000, 100) N/m is the default;
the calibration study's ``arm_stiffness`` axis draws K_a around another mean, and the arc-following
planners then rescale their lead so that they open the door as they do at 3 kN/m
(:func:`safediff_core.policies.planners.schedule_for_arm_stiffness`).
"""

from __future__ import annotations

from safediff_core.errors import ConfigError

PAPER_ARM_STIFFNESS = 3000.0
"""Mean translational impedance stiffness of the paper's table (N/m); ``RandomizationConfig.ee_stiffness``."""

GRASP_STIFFNESS = 20000.0
"""Stiffness of the compliant grasp (N/m): a gripper's fingers and pads give about 1 mm per 20 N."""

ARM_STIFFNESS_RANGE = (1000.0, 15000.0)
"""Arm stiffness means the axis accepts (N/m): softer than 1 kN/m the arm sags under the door's
friction, stiffer than 15 kN/m it approaches the grasp and the 500 Hz impedance law's stable range."""


def series_stiffness(arm: float, grasp: float = GRASP_STIFFNESS) -> float:
    """K_s of the arm and the grasp in series (N/m): the handle's force per metre of plan error."""
    return arm * grasp / (arm + grasp)


def check_arm_stiffness(value: float | None, name: str) -> None:
    """One :class:`ConfigError` line naming ``name`` unless ``value`` is ``None`` or in range."""
    low, high = ARM_STIFFNESS_RANGE
    if value is not None and not low <= value <= high:
        raise ConfigError(f"{name} must lie in [{low:g}, {high:g}] N/m, got {value:g}")

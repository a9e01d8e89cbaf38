"""Planners and the receding-horizon loop shared by every method.

A *planner* maps the latest observation to the next ``L`` planned tool states, ``(L, 7)``. The
:func:`run_episode` loop executes the first planned state(s) through the environment's impedance
controller and replans at the 10 Hz policy rate. Learned methods plug in as planners too.
"""

from safediff_core.policies.admittance import AdmittanceConfig, AdmittancePlanner
from safediff_core.policies.planners import (
    GeometricPlanner,
    OraclePlanner,
    Planner,
    PlannerContext,
)
from safediff_core.policies.rollout import EpisodeResult, run_episode

__all__ = [
    "AdmittanceConfig",
    "AdmittancePlanner",
    "EpisodeResult",
    "GeometricPlanner",
    "OraclePlanner",
    "Planner",
    "PlannerContext",
    "run_episode",
]

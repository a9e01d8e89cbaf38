"""The planner each method is evaluated with, registered under the method's name.

A non-learned reference registers its builder here with :func:`register_planner`; a learned method
needs none: it plans through its checkpoint (:class:`~safediff_core.policies.learned.LearnedPlanner`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.task.methods import get_method

if TYPE_CHECKING:
    from safediff_core.policies import Planner

PlannerBuilder = Callable[[EvalConfig], "Planner"]
PLANNER_BUILDERS: dict[str, PlannerBuilder] = {}
"""Method name -> the builder of its planner (non-learned methods)."""


def register_planner(name: str) -> Callable[[PlannerBuilder], PlannerBuilder]:
    """Decorator: register the builder of method ``name``'s planner."""

    def register(builder: PlannerBuilder) -> PlannerBuilder:
        PLANNER_BUILDERS[name] = builder
        return builder

    return register


@register_planner("oracle")
def _oracle(config: EvalConfig) -> Planner:
    from safediff_core.policies import OraclePlanner

    return OraclePlanner()


@register_planner("geometric")
def _geometric(config: EvalConfig) -> Planner:
    from safediff_core.policies import GeometricPlanner

    return GeometricPlanner(hinge_error_m=config.hinge_noise_m, lateral_offset_m=config.lateral_offset_m)


@register_planner("admittance")
def _admittance(config: EvalConfig) -> Planner:
    from safediff_core.policies import AdmittancePlanner

    return AdmittancePlanner(hinge_error_m=config.hinge_noise_m, lateral_offset_m=config.lateral_offset_m)


def _learned(config: EvalConfig) -> Planner:
    from safediff_core.policies.learned import LearnedPlanner

    return LearnedPlanner.from_checkpoint(
        Path(config.checkpoint), method=config.method, sample_steps=config.sample_steps
    )


def evaluation_threads(config: EvalConfig) -> int:
    """Torch threads of an evaluation's planning: one per worker process when there are several
    (the workers share the cores), two in the caller's own process."""
    return 1 if config.workers > 1 else 2


def make_planner(config: EvalConfig) -> Planner:
    """The planner of ``config.method``: its registered builder, or its checkpoint for a learned one."""
    if get_method(config.method).learned:
        return _learned(config)
    if config.method not in PLANNER_BUILDERS:
        raise ConfigError(f"method {config.method!r} is not learned and has no registered planner builder")
    return PLANNER_BUILDERS[config.method](config)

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
    from safediff_core.policies.force_ablation import ForceDonors

PlannerBuilder = Callable[[EvalConfig], "Planner"]
PLANNER_BUILDERS: dict[str, PlannerBuilder] = {}
"""Method name -> the builder of its planner (non-learned methods)."""


def register_planner(name: str) -> Callable[[PlannerBuilder], PlannerBuilder]:
    """Decorator: register the builder of method ``name``'s planner."""

    def register(builder: PlannerBuilder) -> PlannerBuilder:
        PLANNER_BUILDERS[name] = builder
        return builder

    return register


def _schedule(config: EvalConfig):
    """The arc followers' lead schedule for the evaluation's arm."""
    from safediff_core.policies.planners import ArcFollowerConfig, schedule_for_arm_stiffness

    return schedule_for_arm_stiffness(ArcFollowerConfig(), config.regime.arm_stiffness)


@register_planner("oracle")
def _oracle(config: EvalConfig) -> Planner:
    from safediff_core.policies import OraclePlanner

    return OraclePlanner(_schedule(config))


@register_planner("geometric")
def _geometric(config: EvalConfig) -> Planner:
    from safediff_core.policies import GeometricPlanner

    return GeometricPlanner(config.hinge_noise_m, config.lateral_offset_m, _schedule(config))


@register_planner("admittance")
def _admittance(config: EvalConfig) -> Planner:
    from safediff_core.policies import AdmittancePlanner

    return AdmittancePlanner(
        hinge_error_m=config.hinge_noise_m, lateral_offset_m=config.lateral_offset_m, config=_schedule(config)
    )


@register_planner("proprio")
def _proprio(config: EvalConfig) -> Planner:
    from safediff_core.policies.proprioceptive import ProprioceptivePlanner

    return ProprioceptivePlanner(config=_schedule(config))


def _learned(config: EvalConfig) -> Planner:
    from safediff_core.policies.learned import LearnedPlanner

    planner = LearnedPlanner.from_checkpoint(
        Path(config.checkpoint), method=config.method, sample_steps=config.sample_steps
    )
    if config.force_ablation is None:
        return planner
    from safediff_core.policies.force_ablation import ForceAblatedPlanner

    donors = None
    if config.force_ablation != "zero":
        source = Path(config.force_donors) if config.force_donors is not None else None
        donors = training_force_donors(Path(config.checkpoint), source)
    return ForceAblatedPlanner(planner, config.force_ablation, donors, execute=config.regime.execute)


def training_force_donors(checkpoint: Path, dataset: Path | None = None) -> ForceDonors:
    """The force histories of the first ``train`` episodes of ``dataset``, by default the dataset
    ``checkpoint`` was trained on (its ``config.json`` names it, relative to the project root)."""
    from safediff_core.data.storage import read_episode_arrays
    from safediff_core.models.checkpoint import CheckpointError, resolve_checkpoint_dir
    from safediff_core.paths import project_root
    from safediff_core.policies.force_ablation import DONOR_EPISODES, ForceDonors
    from safediff_core.utils.atomic import read_json_object

    split = "train"
    if dataset is None:
        folder = resolve_checkpoint_dir(checkpoint)
        meta = read_json_object(folder / "config.json", CheckpointError, "it is not a safediff checkpoint")
        dataset, split = project_root() / meta.get("dataset", ""), meta.get("split", "train")
    return ForceDonors.of(read_episode_arrays(Path(dataset) / split, "force_histories", DONOR_EPISODES))


def evaluation_threads(config: EvalConfig) -> int:
    """Torch threads of an evaluation's planning: one per worker process when there are several
    (the workers share the cores), two in the caller's own process."""
    return 1 if config.workers > 1 else 2


def make_planner(config: EvalConfig) -> Planner:
    """The planner of ``config.method``: its registered builder, or its checkpoint for a learned one;
    refused when it plans fewer states than ``config.regime.execute`` asks to execute."""
    if get_method(config.method).learned:
        planner = _learned(config)
    elif config.method not in PLANNER_BUILDERS:
        raise ConfigError(f"method {config.method!r} is not learned and has no registered planner builder")
    else:
        planner = PLANNER_BUILDERS[config.method](config)
    if config.regime.execute > planner.horizon:
        raise ConfigError(
            f"--execute {config.regime.execute} exceeds the {config.method} planner's horizon of {planner.horizon}"
        )
    return planner

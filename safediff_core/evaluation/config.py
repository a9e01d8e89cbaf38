"""What one evaluation run is: the method, the scenario set and how it runs (:class:`EvalConfig`).

Light to import (no PyBullet, no torch), so the command line checks its arguments and answers in one
line before the simulator loads.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from safediff_core.errors import ConfigError
from safediff_core.sim import robot_model
from safediff_core.task.methods import get_method
from safediff_core.task.regime import Regime
from safediff_core.task.splits import get_split
from safediff_core.utils.fingerprint import added_field, fingerprint_dict
from safediff_core.utils.inputs import check_count, check_finite, check_seed, parse_scheduler

MAX_PLANNER_ERROR_M = 0.2
"""The largest hinge error or lateral offset a reference planner takes (m): beyond it the believed arc
misses the handle by more than the grasp holds, so every episode fails in physics, not in planning."""


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run."""

    method: str
    split: str
    episodes: int
    seed: int = 0
    """Base seed of the scenario set (the same for every method)."""
    regime: Regime = field(default_factory=Regime)
    """The conditions the scenarios run under (disturbance, arm, grasp, planned states per plan, real-proxy
    shifts): :class:`~safediff_core.task.regime.Regime`."""
    hinge_noise_m: float = 0.03
    """Hinge-estimate error of the ``geometric`` and ``admittance`` planners."""
    lateral_offset_m: float = 0.0
    """Constant lateral target offset of the ``geometric`` and ``admittance`` planners."""
    workers: int = 1
    """Local worker processes (ignored when ``scheduler`` is set)."""
    scheduler: str | None = None
    """``tcp://HOST:PORT`` of a Dask scheduler whose workers run the scenarios instead of local
    processes. Not part of :meth:`record`: the results are the same wherever they ran, so a set begun
    on a cluster is found again by a local run and the other way round."""
    checkpoint: str | None = None
    batch: int = 1
    """Environments each worker runs in lockstep, planned in one model batch (learned methods only;
    the non-learned planners run one environment at a time whatever this says)."""
    sample_steps: int | None = added_field(None)
    """DDIM steps per plan of a diffusion method; ``None``: its checkpoint's own setting."""
    force_ablation: str | None = added_field(None)
    """A learned method shown another force history instead of the measured one
    (``policies.force_ablation.FORCE_ABLATIONS``: the training mean, another training episode's
    force, zeros); ``None``: the measured force."""
    force_donors: str | None = added_field(None)
    """The dataset folder whose ``train`` episodes supply an ablation's forces; ``None``: the dataset
    the checkpoint was trained on (its ``config.json`` names it)."""

    def record(self) -> dict:
        """The config as stored in ``metrics.json``, by which a stored result is found again: the fields
        (the regime's flattened, ``disturbance`` whether one ran), the fields added since the first
        results only where set (``utils.fingerprint``), the lockstep size that ran as ``batch``, and for a
        learned method what its images are (``sim.robot_model.FRAMES_VERSION``, from version 2 on)."""
        record = fingerprint_dict(self, exclude=("regime", "scheduler"))
        record["batch"] = self.lockstep  # what ran, so every caller's results match
        if get_method(self.method).learned and robot_model.FRAMES_VERSION > 1:
            record["frames"] = robot_model.FRAMES_VERSION  # a learned planner's results are its images'
        return {**record, "disturbance": not self.regime.calm, **self.regime.record()}

    @classmethod
    def from_record(cls, record: Mapping[str, Any], **changes: Any) -> EvalConfig:
        """The configuration a stored ``metrics.json`` names (:meth:`record`'s inverse), with ``changes``
        (e.g. ``scheduler=``) applied: a stored evaluation can be run again exactly."""
        own = {f.name for f in dataclasses.fields(cls)} - {"regime"}
        fields = {k: v for k, v in record.items() if k in own}
        if record.get("frames", 1) != robot_model.FRAMES_VERSION and get_method(fields["method"]).learned:
            raise ConfigError(
                f"the record's images are frames version {record.get('frames', 1)}, this code renders "
                f"version {robot_model.FRAMES_VERSION}: it cannot be run again as it ran"
            )
        regime = {k: v for k, v in record.items() if k not in own and k not in ("disturbance", "frames")}
        if not record.get("disturbance", False) and "disturbance_kind" in regime:
            raise ConfigError("a record with a disturbance kind must say disturbance: true")
        return cls(**fields, regime=Regime.from_record(regime), **changes)

    @property
    def lockstep(self) -> int:
        """Environments a worker runs in lockstep: ``batch``, but at most an even share of the
        episodes, so every worker gets some (10 trials on 2 workers run as 2 x 5, not 10 on one core
        beside an idle one); 1 for the non-learned planners."""
        if not get_method(self.method).learned:
            return 1
        return max(1, min(self.batch, -(-self.episodes // self.workers)))

    def __post_init__(self) -> None:
        method = get_method(self.method)
        get_split(self.split)
        if not isinstance(self.regime, Regime):
            raise ConfigError(f"EvalConfig.regime must be a Regime, got {type(self.regime).__name__}")
        self.regime.check_split(self.split)
        check_count(self.episodes, "--episodes")
        check_count(self.workers, "--workers", maximum=1024)
        if self.scheduler is not None:
            parse_scheduler(self.scheduler)
        check_count(self.batch, "--batch", maximum=4096)
        check_seed(self.seed)
        check_finite(self.hinge_noise_m, "--hinge-noise", 0.0, MAX_PLANNER_ERROR_M)
        check_finite(self.lateral_offset_m, "--lateral-offset", -MAX_PLANNER_ERROR_M, MAX_PLANNER_ERROR_M)
        if method.learned and self.checkpoint is None:
            raise ConfigError(f"method {self.method!r} is learned and needs --checkpoint RUN_DIR")
        if self.sample_steps is not None and (not method.learned or self.sample_steps <= 0):
            raise ConfigError(f"sample_steps must be > 0 and given for a learned method, got {self.sample_steps}")
        if self.force_ablation is not None:
            from safediff_core.policies.force_ablation import FORCE_ABLATIONS

            if not method.learned:
                raise ConfigError(f"--force-ablation applies to a learned method, not {self.method!r}")
            if not method.reads_force:
                raise ConfigError(f"--force-ablation replaces a force history: {self.method!r} reads none")
            if self.force_ablation not in FORCE_ABLATIONS:
                raise ConfigError(
                    f"unknown --force-ablation {self.force_ablation!r}: choose one of {', '.join(FORCE_ABLATIONS)}"
                )
        if self.force_donors is not None and self.force_ablation in (None, "zero"):
            raise ConfigError("force_donors supplies the forces of a 'mean' or 'other' force ablation only")

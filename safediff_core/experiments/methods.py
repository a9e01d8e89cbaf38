"""Every method by name (the one method table), and what one evaluation run is.

Light to import (no PyBullet, no torch), so the command line can check its arguments and answer in
one line before the simulator loads. Adding a method is one row of :data:`METHODS` plus its code: a
planner builder for a non-learned planner, or, for a learned one, its network's entry in the model
registry (:data:`safediff_core.models.registry.METHOD_SPECS`, a test keeps the two in step).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from safediff_core.errors import ConfigError
from safediff_core.task.splits import get_split

if TYPE_CHECKING:
    from safediff_core.policies import Planner


def _oracle(config: EvalConfig) -> Planner:
    from safediff_core.policies import OraclePlanner

    return OraclePlanner()


def _geometric(config: EvalConfig) -> Planner:
    from safediff_core.policies import GeometricPlanner

    return GeometricPlanner(hinge_error_m=config.hinge_noise_m, lateral_offset_m=config.lateral_offset_m)


def _admittance(config: EvalConfig) -> Planner:
    from safediff_core.policies import AdmittancePlanner

    return AdmittancePlanner(hinge_error_m=config.hinge_noise_m, lateral_offset_m=config.lateral_offset_m)


def _learned(config: EvalConfig) -> Planner:
    from safediff_core.policies.learned import LearnedPlanner

    return LearnedPlanner.from_checkpoint(
        Path(config.checkpoint),
        method=config.method,
        sample_steps=config.sample_steps,
        threads=1 if config.workers > 1 else 2,
    )


@dataclass(frozen=True)
class Method:
    """One row of the method table."""

    name: str
    label: str
    """Name in tables and legends."""
    short_label: str
    """Name on axis ticks."""
    learned: bool
    """Plans from a trained checkpoint (``--checkpoint``); its network is the model registry's entry."""
    build: Callable[[EvalConfig], Planner]
    """The planner an evaluation of ``EvalConfig`` runs."""


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("oracle", "oracle (true arc)", "oracle", False, _oracle),
        Method("geometric", "geometric (3 cm hinge error)", "geometric", False, _geometric),
        Method("admittance", "admittance (adaptive, 3 cm start)", "admittance", False, _admittance),
        Method("safediff", "SafeDiff (V+T)", "SafeDiff V+T", True, _learned),
        Method("safediff_v", "SafeDiff (V)", "SafeDiff V", True, _learned),
        Method("shf", "See-Hear-Feel (Li et al. 2022)", "SHF", True, _learned),
        Method("unidoormanip", "UniDoorManip", "UniDoorManip", True, _learned),
        Method("haptic_act", "Haptic-ACT", "Haptic-ACT", True, _learned),
    )
}
"""Every method: the non-learned references (the privileged oracle, the noisy-hinge geometric planner,
the adaptive admittance planner on the same noisy hinge), then the learned methods."""

REFERENCE_METHODS = tuple(name for name, m in METHODS.items() if not m.learned)
LEARNED_METHODS = tuple(name for name, m in METHODS.items() if m.learned)

VARIANTS = {"+dagger": ("+ DAgger", "+ DAgger")}
"""Suffixes of derived result keys (a method trained further), with their long and short label suffix."""


RESULT_KEYS = tuple(METHODS) + tuple(f"{m}{s}" for s in VARIANTS for m in LEARNED_METHODS)
"""Every key a result table may carry: the methods and their derived variants."""


def get_method(name: str) -> Method:
    """Method lookup with an error that lists the valid names."""
    if name not in METHODS:
        raise ConfigError(f"unknown method {name!r}: choose one of {', '.join(METHODS)}")
    return METHODS[name]


def method_label(key: str, short: bool = False) -> str:
    """The label of a method or a derived key (``safediff+dagger``); unknown keys label themselves."""
    for suffix, labels in VARIANTS.items():
        if key.endswith(suffix) and key[: -len(suffix)] in METHODS:
            return f"{method_label(key[: -len(suffix)], short)} {labels[short]}"
    if key not in METHODS:
        return key
    return METHODS[key].short_label if short else METHODS[key].label


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run."""

    method: str
    split: str
    episodes: int
    seed: int = 0
    """Base seed of the scenario set (the same for every method)."""
    disturbance: bool = False
    """Periodic impulsive disturbance (1.5 Hz, 0.03 m) of the commanded target."""
    hinge_noise_m: float = 0.03
    """Hinge-estimate error of the ``geometric`` and ``admittance`` planners."""
    lateral_offset_m: float = 0.0
    """Constant lateral target offset of the ``geometric`` and ``admittance`` planners."""
    workers: int = 1
    checkpoint: str | None = None
    batch: int = 1
    """Environments each worker runs in lockstep, planned in one model batch (learned methods only;
    the non-learned planners run one environment at a time whatever this says)."""
    shifts: tuple[str, ...] | None = None
    """Real-proxy splits only: apply just these groups of the real-proxy domain's shifts
    (``safediff_core.sim.domains.SHIFT_GROUPS``; ``()`` = the main simulator on the proxy's doors), the
    per-shift ablation. ``None``: the split's whole domain."""
    sample_steps: int | None = None
    """DDIM steps per plan of a diffusion method; ``None``: its checkpoint's own setting."""

    def record(self) -> dict:
        """The config as stored in ``metrics.json``; ``shifts`` and ``sample_steps`` only when set, so
        results stored before those fields existed still match their configuration."""
        record = asdict(self)
        record["batch"] = self.lockstep  # what ran, so every caller's results match
        if self.sample_steps is None:
            del record["sample_steps"]
        if self.shifts is None:
            del record["shifts"]
        else:
            record["shifts"] = list(self.shifts)
        return record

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
        split = get_split(self.split)
        if self.episodes <= 0:
            raise ConfigError(f"--episodes must be > 0, got {self.episodes}")
        if self.workers <= 0:
            raise ConfigError(f"--workers must be > 0, got {self.workers}")
        if self.batch <= 0:
            raise ConfigError(f"--batch must be > 0, got {self.batch}")
        if method.learned and self.checkpoint is None:
            raise ConfigError(f"method {self.method!r} is learned and needs --checkpoint RUN_DIR")
        if self.sample_steps is not None and (not method.learned or self.sample_steps <= 0):
            raise ConfigError(f"sample_steps must be > 0 and given for a learned method, got {self.sample_steps}")
        if self.shifts is not None:
            from safediff_core.sim.domains import SHIFT_GROUPS

            if split.domain != "real_proxy":
                raise ConfigError(f"shifts apply to the real-proxy splits only, not {self.split!r}")
            unknown = set(self.shifts) - set(SHIFT_GROUPS)
            if unknown:
                raise ConfigError(f"unknown shift group(s) {sorted(unknown)}: choose from {', '.join(SHIFT_GROUPS)}")


METHOD_LABELS: dict[str, str] = {key: method_label(key) for key in RESULT_KEYS}
"""Label of every result key, for tables and legends."""
SHORT_LABELS: dict[str, str] = {key: method_label(key, short=True) for key in RESULT_KEYS}
"""Short label of every result key, for axis ticks."""

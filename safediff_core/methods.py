"""Which methods exist and what one evaluation run is: light to import (no PyBullet), so the CLI
can check its arguments and answer in one line before the simulator loads."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from safediff_core.profiles import SPLIT_DOORS

REFERENCE_METHODS = ("oracle", "geometric", "admittance")
"""Non-learned planners: the privileged oracle, the noisy-hinge geometric planner, and the adaptive
admittance planner built on the same noisy hinge."""
LEARNED_METHODS = ("safediff", "safediff_v", "shf", "unidoormanip", "haptic_act")
"""Learned methods: they plan from a trained checkpoint (``--checkpoint``)."""
METHODS = REFERENCE_METHODS + LEARNED_METHODS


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
    (``safediff_core.domains.SHIFT_GROUPS``; ``()`` = the main simulator on the proxy's doors), the
    per-shift ablation. ``None``: the split's whole domain."""

    def record(self) -> dict:
        """The config as stored in ``metrics.json``; ``shifts`` only when set, so results stored before
        the field existed still match their configuration."""
        record = asdict(self)
        if self.shifts is None:
            del record["shifts"]
        else:
            record["shifts"] = list(self.shifts)
        return record

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}: choose one of {', '.join(METHODS)}")
        if self.split not in SPLIT_DOORS:
            raise ValueError(f"unknown split {self.split!r}: choose one of {', '.join(SPLIT_DOORS)}")
        if self.episodes <= 0:
            raise ValueError(f"--episodes must be > 0, got {self.episodes}")
        if self.workers <= 0:
            raise ValueError(f"--workers must be > 0, got {self.workers}")
        if self.batch <= 0:
            raise ValueError(f"--batch must be > 0, got {self.batch}")
        if self.method in LEARNED_METHODS and self.checkpoint is None:
            raise ValueError(f"method {self.method!r} is learned and needs --checkpoint RUN_DIR")
        if self.shifts is not None:
            from safediff_core.domains import SHIFT_GROUPS

            if not self.split.startswith("proxy_"):
                raise ValueError(f"shifts apply to the real-proxy splits only, not {self.split!r}")
            unknown = set(self.shifts) - set(SHIFT_GROUPS)
            if unknown:
                raise ValueError(f"unknown shift group(s) {sorted(unknown)}: choose from {', '.join(SHIFT_GROUPS)}")

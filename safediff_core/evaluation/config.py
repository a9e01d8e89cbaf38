"""What one evaluation run is: the method, the scenario set and how it runs (:class:`EvalConfig`).

Light to import (no PyBullet, no torch), so the command line checks its arguments and answers in one
line before the simulator loads.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from safediff_core.errors import ConfigError
from safediff_core.sim.doors import check_grasp_shift
from safediff_core.sim.stiffness import check_arm_stiffness
from safediff_core.task.methods import get_method
from safediff_core.task.splits import get_split
from safediff_core.utils.inputs import check_count, check_finite, check_seed, parse_scheduler

MAX_PLANNER_ERROR_M = 0.2
"""The largest hinge error or lateral offset a reference planner takes (m): beyond it the believed arc
misses the handle by more than the grasp holds, so every episode fails in physics, not in planning."""

MAX_EXECUTE = 64
"""The most planned states a plan may execute (the planner's own horizon L is checked when it is built)."""


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run."""

    method: str
    split: str
    episodes: int
    seed: int = 0
    """Base seed of the scenario set (the same for every method)."""
    disturbance: bool = False
    """The periodic disturbance (1.5 Hz) of ``disturbance_kind``."""
    disturbance_kind: str | None = None
    """Which disturbance (``sim.disturbance.DISTURBANCE_KINDS``, each at its calibrated size); ``None``:
    the default kind (``sim.disturbance.DEFAULT_KIND``, the 25 N lean on the arm)."""
    disturbance_size: float | None = None
    """The disturbance's size in its kind's unit (``sim.disturbance.SIZE_FIELDS``: the jump in m, a
    push's impulse in N s, the lean's force in N); ``None``: the kind's calibrated size."""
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
    shifts: tuple[str, ...] | None = None
    """Real-proxy splits only: apply just these groups of the real-proxy domain's shifts
    (``safediff_core.sim.domains.SHIFT_GROUPS``; ``()`` = the main simulator on the proxy's doors), the
    per-shift ablation. ``None``: the split's whole domain."""
    sample_steps: int | None = None
    """DDIM steps per plan of a diffusion method; ``None``: its checkpoint's own setting."""
    execute: int = 1
    """Planned states handed to the controller per plan, 1..L (1: replan at every 10 Hz tick, the
    paper's setting; more: the plan runs open loop for that many ticks, as diffusion policies are
    usually deployed)."""
    arm_stiffness: float | None = None
    """Mean of the arm's impedance stiffness (N/m, :mod:`safediff_core.sim.stiffness`; the paper's spread
    kept); the arc-following references plan with the lead schedule of that arm
    (``policies.planners.schedule_for_arm_stiffness``). ``None``: the split's own (the paper's 3 kN/m)."""
    grasp_shift_m: float = 0.0
    """Where along the panel the fingers hold each handle, from its centre (m, + away from the hinge;
    ``EnvConfig.grasp_shift_m``): a radius the camera cannot see. 0: the handle's centre."""
    force_ablation: str | None = None
    """A learned method shown another force history instead of the measured one
    (``policies.force_ablation.FORCE_ABLATIONS``: the training mean, another training episode's
    force, zeros); ``None``: the measured force."""
    force_donors: str | None = None
    """The dataset folder whose ``train`` episodes supply an ablation's forces; ``None``: the dataset
    the checkpoint was trained on (its ``config.json`` names it)."""

    def record(self) -> dict:
        """The config as stored in ``metrics.json``; ``shifts``, ``sample_steps``, ``execute``,
        ``arm_stiffness``, ``grasp_shift_m`` and ``force_ablation`` only when set, so results stored before those fields
        existed still match their configuration; a disturbed run names the kind that ran."""
        record = asdict(self)
        record["batch"] = self.lockstep  # what ran, so every caller's results match
        del record["scheduler"]
        optional = (
            ("sample_steps", None),
            ("execute", 1),
            ("force_ablation", None),
            ("force_donors", None),
            ("disturbance_size", None),
            ("arm_stiffness", None),
            ("grasp_shift_m", 0.0),
        )
        for name, default in optional:
            if record[name] == default:
                del record[name]
        if not self.disturbance:
            del record["disturbance_kind"]
        else:  # the kind that ran, so a stored run of another default kind never matches
            record["disturbance_kind"] = self.resolved_disturbance_kind
        if self.shifts is None:
            del record["shifts"]
        else:
            record["shifts"] = list(self.shifts)
        return record

    @property
    def resolved_disturbance_kind(self) -> str:
        """``disturbance_kind``, or the default kind where it is ``None``."""
        from safediff_core.sim.disturbance import DEFAULT_KIND

        return self.disturbance_kind or DEFAULT_KIND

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
        check_count(self.episodes, "--episodes")
        check_count(self.workers, "--workers", maximum=1024)
        if self.scheduler is not None:
            parse_scheduler(self.scheduler)
        check_count(self.batch, "--batch", maximum=4096)
        check_seed(self.seed)
        if self.disturbance_kind is not None or self.disturbance_size is not None:
            from safediff_core.sim.disturbance import DISTURBANCE_KINDS, disturbance_of_kind

            if not self.disturbance:
                raise ConfigError("--disturbance-kind and --disturbance-size need --disturbance")
            if self.disturbance_kind is not None and self.disturbance_kind not in DISTURBANCE_KINDS:
                raise ConfigError(
                    f"unknown disturbance kind {self.disturbance_kind!r}: choose one of {', '.join(DISTURBANCE_KINDS)}"
                )
            disturbance_of_kind(self.resolved_disturbance_kind, self.disturbance_size)  # a bad size: one line
        check_finite(self.hinge_noise_m, "--hinge-noise", 0.0, MAX_PLANNER_ERROR_M)
        check_finite(self.lateral_offset_m, "--lateral-offset", -MAX_PLANNER_ERROR_M, MAX_PLANNER_ERROR_M)
        if method.learned and self.checkpoint is None:
            raise ConfigError(f"method {self.method!r} is learned and needs --checkpoint RUN_DIR")
        if self.sample_steps is not None and (not method.learned or self.sample_steps <= 0):
            raise ConfigError(f"sample_steps must be > 0 and given for a learned method, got {self.sample_steps}")
        check_count(self.execute, "--execute", maximum=MAX_EXECUTE)
        check_arm_stiffness(self.arm_stiffness, "--arm-stiffness")
        check_grasp_shift(self.grasp_shift_m, "--grasp-shift")
        if self.force_ablation is not None:
            from safediff_core.policies.force_ablation import FORCE_ABLATIONS

            if not method.learned:
                raise ConfigError(f"--force-ablation applies to a learned method, not {self.method!r}")
            if self.force_ablation not in FORCE_ABLATIONS:
                raise ConfigError(
                    f"unknown --force-ablation {self.force_ablation!r}: choose one of {', '.join(FORCE_ABLATIONS)}"
                )
        if self.force_donors is not None and self.force_ablation in (None, "zero"):
            raise ConfigError("force_donors supplies the forces of a 'mean' or 'other' force ablation only")
        if self.shifts is not None:
            from safediff_core.sim.domains import SHIFT_GROUPS

            if split.domain != "real_proxy":
                raise ConfigError(f"shifts apply to the real-proxy splits only, not {self.split!r}")
            unknown = set(self.shifts) - set(SHIFT_GROUPS)
            if unknown:
                raise ConfigError(f"unknown shift group(s) {sorted(unknown)}: choose from {', '.join(SHIFT_GROUPS)}")

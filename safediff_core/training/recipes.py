"""Optimisation recipes of the learned planners, and the network each profile trains, one per profile.

Two recipes (:func:`train_config_for_profile`):

* ``paper``: the paper's AdamW at lr 1e-4, x 0.985 per epoch, batch 256, 500 epochs.
* ``cpu`` (profiles smoke / quick / full): the same AdamW and EMA, but batch 64 and lr 1e-3 with a
  linear warm-up and a cosine decay to zero. The paper's recipe assumes ~10^5 optimiser steps; a
  2-core CPU gives a few thousand in a ``make reproduce`` budget, so the CPU recipe takes larger
  steps (the comparison: ``benchmarks/results/design_decisions.md``, "CPU recipe"). Cosine rather
  than exponential decay because a run of a few epochs should end at a small learning rate whatever
  its length.

The network (:func:`model_config_for_profile`) is each method's own, paper-size one at every profile
except ``smoke``, which trains the same architecture at 13-45 thousand parameters (50-190x fewer):
``smoke`` checks that every notebook runs end to end, so its models only have to exercise every
layer, and their training and planning then cost a fraction of the full-size networks'. Every profile
below ``paper`` plans with 2 DDIM steps instead of the paper's 10 (:data:`PROFILE_SAMPLE_STEPS`).
A CPU-sized SafeDiff (U-Net channels 16-32-64-128) was tried as the ``quick`` default and planned
worse for little speed ("CPU-sized SafeDiff" in ``benchmarks/results/design_decisions.md``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from safediff_core.errors import ConfigError
from safediff_core.models.common import PlanIOConfig
from safediff_core.models.diffusion import DiffusionConfig
from safediff_core.models.registry import default_config, method_spec
from safediff_core.task.methods import get_method
from safediff_core.task.profiles import get_profile
from safediff_core.task.regime import Regime
from safediff_core.utils.fingerprint import fingerprint_dict
from safediff_core.utils.inputs import check_seed


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings. The defaults are the paper's optimiser (AdamW at lr 1e-4, x 0.985 per epoch,
    batch 256) over fewer epochs than its 500; every profile sets its own recipe
    (:func:`train_config_for_profile`, the module docstring)."""

    epochs: int = 50
    batch_size: int = 256
    lr: float = 1e-4
    lr_schedule: str = "exponential"
    """``"exponential"``: x ``lr_decay`` after every epoch (the paper); ``"cosine"``: to zero at the end."""
    lr_decay: float = 0.985
    warmup_steps: int = 0
    """Linear learning-rate warm-up (optimiser steps)."""
    ema_decay: float = 0.995
    weight_decay: float = 1e-6
    val_fraction: float = 0.1
    rollout_episodes: int = 4
    """Closed-loop ``val`` episodes per epoch for checkpoint selection (0: select by validation loss)."""
    rollout_every: int = 1
    """Roll out every this many epochs (and always after the last one); ``best/`` is chosen among
    the epochs that were rolled out (Diffusion Policy's ``rollout_every``)."""
    rollout_regime: Regime = field(default_factory=Regime)
    """The conditions the rollouts run in (:class:`~safediff_core.task.regime.Regime`: planned states per
    plan, disturbance, arm, grasp): the regime the model will be evaluated in, so that ``best/`` is chosen
    on the policy that is evaluated. The default: the paper's calm task, replanning every tick."""
    seed: int = 0
    threads: int = 2
    """Torch intra-op threads on the CPU."""

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "threads", "rollout_every"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"TrainConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.lr_schedule not in ("exponential", "cosine"):
            raise ConfigError(f"TrainConfig.lr_schedule must be 'exponential' or 'cosine', got {self.lr_schedule!r}")
        if not 0 < self.lr_decay <= 1 or not 0 < self.ema_decay < 1:
            raise ConfigError("TrainConfig.lr_decay must lie in (0, 1] and ema_decay in (0, 1)")
        if self.warmup_steps < 0 or self.rollout_episodes < 0:
            raise ConfigError("TrainConfig.warmup_steps and rollout_episodes must be >= 0")
        check_seed(self.seed)
        if not isinstance(self.rollout_regime, Regime):
            raise ConfigError(f"TrainConfig.rollout_regime must be a Regime, got {type(self.rollout_regime).__name__}")

    def fingerprint_record(self) -> dict:
        """The recipe as a run folder's fingerprint digests it: every field, the rollouts' regime as the
        ``rollout_*`` fields it differs from the calm task in (``rollout_disturbance`` the kind), so a run
        at the calm defaults keeps the name it had before its rollouts had a regime."""
        regime = {("disturbance" if k == "disturbance_kind" else k): v for k, v in self.rollout_regime.record().items()}
        return {**fingerprint_dict(self, exclude=("rollout_regime",)), **{f"rollout_{k}": v for k, v in regime.items()}}

    def record(self) -> dict:
        """The recipe as a run's settings and every checkpoint's ``config.json`` store it:
        :meth:`fingerprint_record` with the three rollout fields runs have always stored written out."""
        regime = self.rollout_regime
        always = {
            "rollout_execute": regime.execute,
            "rollout_disturbance": regime.disturbance,
            "rollout_arm_stiffness": regime.arm_stiffness,
        }
        return {**always, **self.fingerprint_record()}


CPU_RECIPE = {"batch_size": 64, "lr": 1e-3, "lr_schedule": "cosine", "warmup_steps": 200}
ROLLOUT_EPISODES = {"smoke": 2, "quick": 40, "full": 40, "paper": 100}
"""Closed-loop validation episodes per epoch (run in lockstep, planned in one batch). Four, then eight
at ``quick`` picked the wrong checkpoint: their ranking of epochs was the reverse of the 40-scenario
test set's, and a success more or less (12.5 points of SuR) decided it. ``full`` keeps ``quick``'s
40, so that its training is ``quick``'s recipe."""


CPU_ROLLOUT_EVERY = 2
"""The main trainings of the CPU recipe roll out every second epoch, so ``quick``'s two-epoch runs
roll out after their last epoch only. The cosine schedule ends at a learning rate of zero, and in every
two-epoch run logged at ``quick`` (the shipped models' and ``benchmarks/results/seed_study.md``'s
default rows) the rollouts chose that last epoch, so the first epoch's rollout (its cost:
``benchmarks/results/training_budget.md``) chose nothing. Longer runs (an ``epochs`` override) still
choose among every second epoch."""


def train_config_for_profile(profile_name: str, proxy: bool = False, dagger: bool = False, **overrides) -> TrainConfig:
    """The recipe of a profile: the paper's at ``paper``, the CPU recipe below it; ``overrides`` win.

    ``proxy``: the recipe of the real-proxy trainings (Table 2 analogue): ``profile.proxy_epochs``
    epochs over the ~10x smaller data, rolled out every fifth epoch so the rollouts (whose cost does
    not shrink with the data) stay a fraction of the run. ``dagger``: a DAgger round, which continues
    a trained model on the aggregated data for ``profile.dagger_epochs``.
    """
    profile = get_profile(profile_name)
    values = {"epochs": profile.train_epochs, "rollout_episodes": ROLLOUT_EPISODES.get(profile.name, 4)}
    if proxy:
        values.update(epochs=profile.proxy_epochs, rollout_every=min(5, profile.proxy_epochs))
    if dagger:
        values.update(epochs=profile.dagger_epochs)
    if profile.name != "paper":
        values.update(CPU_RECIPE)
        if not proxy:
            values["rollout_every"] = CPU_ROLLOUT_EVERY
    values.update({k: v for k, v in overrides.items() if v is not None})
    return TrainConfig(**values)


def model_config_for_profile(profile_name: str, method: str) -> PlanIOConfig:
    """The network ``method`` trains at a profile: the method's own config, shrunk at ``smoke``."""
    get_profile(profile_name)
    base = method_spec(method).config_class()
    if profile_name == "smoke":
        base = dataclasses.replace(base, **get_method(method).smoke_network)
    return default_config(method, base)


PROFILE_SAMPLE_STEPS = {"smoke": 2, "quick": 2, "full": 2}
"""DDIM steps per plan of the diffusion planners below ``paper`` (which keeps the paper's 10).

With clean-plan prediction two steps lose nothing measurable in closed loop at a fraction of the
plan's time, so they cut the validation rollouts of every training, every evaluation and DAgger's
on-policy collection; one step costs force. The closed loop and the latency per step count are in
``benchmarks/results/ddim_steps*.md``."""


def diffusion_config_for_profile(profile_name: str, method: str) -> DiffusionConfig | None:
    """The noise schedule and sampler ``method`` trains with at a profile: the default schedule with
    :data:`PROFILE_SAMPLE_STEPS` DDIM steps below ``paper``; ``None`` (the defaults) at ``paper`` and
    always for a direct regressor."""
    profile = get_profile(profile_name)
    if profile.name not in PROFILE_SAMPLE_STEPS or not method_spec(method).diffusion:
        return None
    return DiffusionConfig(sample_steps=PROFILE_SAMPLE_STEPS[profile.name])


STUDENT_DIMS = (24, 48, 96)
"""U-Net channels of a distilled SafeDiff student at every profile but ``smoke`` (which keeps its own
small network): three levels instead of the teacher's four, 1.2 M parameters against 6.7 M. One pass
of it, traced, fits the 5 ms a plan may take on one CPU thread; the teacher's network needs 7 ms for
one pass alone (``benchmarks/results/samplers.md``)."""


def student_configs(
    profile_name: str, method: str, dims: tuple[int, ...] | None = None
) -> tuple[PlanIOConfig, DiffusionConfig]:
    """The network and sampler of a one-pass student distilled from ``method``'s network at a profile
    (``DiffusionConfig.sampler = "distilled"``, the teacher planning with the profile's DDIM steps):
    the teacher's architecture with ``dims`` (default :data:`STUDENT_DIMS`, or the smoke network's own)."""
    if not method_spec(method).diffusion:
        raise ConfigError(f"{method!r} is a regressor: only a diffusion method has plans to distil")
    teacher = model_config_for_profile(profile_name, method)
    if dims is None and profile_name == "smoke":
        dims = teacher.dims
    network = default_config(method, dataclasses.replace(teacher, dims=tuple(dims or STUDENT_DIMS)))
    teacher_diffusion = diffusion_config_for_profile(profile_name, method) or DiffusionConfig()
    return network, DiffusionConfig(sampler="distilled", sample_steps=1, teacher_steps=teacher_diffusion.sample_steps)


def distils(profile_name: str, method: str) -> bool:
    """Whether ``method`` plans at a profile with a distilled student: its record says it distils
    (``MethodRecord.distils``: SafeDiff V+T and V switch together; the UniDoorManip baseline keeps its
    authors' DDIM), at every profile below ``paper``, which keeps the paper's DDIM. On 150 unseen scenarios
    paired against the teacher's two DDIM steps, the student loses no more than 3 success points and adds
    no more than 0.3 N of mean harmful force, in a third of the plan's time (``benchmarks/results/samplers_*.md``;
    ``docs/design.md``, "One-pass planning")."""
    return get_method(method).distils and get_profile(profile_name).name in PROFILE_SAMPLE_STEPS


def teacher_recipe(profile_name: str, method: str, config: TrainConfig) -> TrainConfig:
    """The recipe of the network a student is distilled from: ``config`` without validation rollouts,
    its ``best/`` the epoch of lowest validation loss.

    A teacher is a source of labels, never the deployed planner: the student distilled from it is the
    policy that is evaluated, and it is selected by rollouts in the regime it is evaluated in. The
    teacher's own rollouts cost a closed-loop pass of a DDIM network per epoch (4 of ``quick``'s 10
    teacher rollouts, 6 of the real-proxy trainings'), and in the shipped ``quick`` runs both teachers'
    rollouts chose the epoch the validation loss chooses (the last). Without rollouts a run has no
    rollout cadence, so ``rollout_every`` takes its default and a teacher's fingerprint does not follow
    its student's. Elsewhere ``config`` is unchanged.
    """
    if not distils(profile_name, method):
        return config
    return dataclasses.replace(config, rollout_episodes=0, rollout_every=1)


def planner_configs(profile_name: str, method: str) -> tuple[PlanIOConfig, DiffusionConfig | None]:
    """The network and sampler of the model that plans for ``method`` at a profile: the distilled
    student's where the profile distils (:func:`distils`), else the trained network's own."""
    if distils(profile_name, method):
        return student_configs(profile_name, method)
    return model_config_for_profile(profile_name, method), diffusion_config_for_profile(profile_name, method)

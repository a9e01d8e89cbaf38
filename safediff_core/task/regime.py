"""The conditions a run happens under (:class:`Regime`): one value for generation, training and evaluation.

A regime is what the world does to the robot and how the robot's plans are run, apart from which method
plans and which scenarios it meets: a periodic disturbance (its kind and size), the arm's impedance
stiffness, where along the handle the fingers hold, how many planned states run per plan, and which of
the real-proxy domain's shifts apply. Every axis of the calibration study is one field of it, so an axis
reaches the demonstrations (``generate``), the checkpoint selection (the training's validation rollouts)
and the evaluation alike, and a new condition is one field here and its test.

A demonstrator is not a condition of the world: the labeller stays with the generation
(``data.generate.GenerateConfig``).

Light to import (no PyBullet, no torch): the command line checks a regime before the simulator loads.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from safediff_core.errors import ConfigError
from safediff_core.sim.disturbance import DEFAULT_KIND, DISTURBANCE_KINDS, SIZE_FIELDS, disturbance_of_kind
from safediff_core.sim.doors import MAX_GRASP_SHIFT_M, check_grasp_shift
from safediff_core.sim.stiffness import PAPER_ARM_STIFFNESS, check_arm_stiffness
from safediff_core.task.splits import get_split
from safediff_core.utils.inputs import check_count

if TYPE_CHECKING:  # the simulator loads only when an environment is built
    from safediff_core.sim.env import DisturbanceConfig, EnvConfig

MAX_EXECUTE = 64
"""The most planned states a plan may execute (the planner's own horizon L is checked when it is built)."""

SIZE_UNITS = {"magnitude_m": "m", "impulse_ns": "N s", "force_n": "N"}


@dataclass(frozen=True)
class Regime:
    """The conditions of one run (the module docstring); the default is the paper's calm task."""

    disturbance: str | None = None
    """The periodic 1.5 Hz disturbance's kind (``sim.disturbance.DISTURBANCE_KINDS``); ``None``: calm."""
    disturbance_size: float | None = None
    """Its size in its kind's unit (``sim.disturbance.SIZE_FIELDS``: the jump in m, a push's impulse in
    N s, the lean's force in N); ``None``: the kind's calibrated size."""
    arm_stiffness: float | None = None
    """Mean of the arm's impedance stiffness (N/m, :mod:`safediff_core.sim.stiffness`; the paper's spread
    kept); the arc-following planners follow that arm's lead schedule. ``None``: the paper's arm."""
    grasp_shift_m: float = 0.0
    """Where along the panel the fingers hold each handle, from its centre (m, + away from the hinge;
    ``EnvConfig.grasp_shift_m``): a radius the camera cannot see. 0: the handle's centre."""
    execute: int = 1
    """Planned states handed to the controller per plan, 1..L (1: replan at every 10 Hz tick, the paper's
    setting; more: the plan runs open loop for that many ticks, as diffusion policies are deployed)."""
    shifts: tuple[str, ...] | None = None
    """Real-proxy splits only: apply just these groups of the real-proxy domain's shifts
    (``sim.domains.SHIFT_GROUPS``; ``()`` = the main simulator on the proxy's doors), the per-shift
    ablation. ``None``: the split's whole domain."""

    def __post_init__(self) -> None:
        if self.disturbance is not None and self.disturbance not in DISTURBANCE_KINDS:
            raise ConfigError(
                f"unknown disturbance kind {self.disturbance!r}: choose one of {', '.join(DISTURBANCE_KINDS)}"
            )
        if self.disturbance_size is not None:
            if self.disturbance is None:
                raise ConfigError("--disturbance-size sizes a disturbance: give --disturbance or --disturbance-kind")
            disturbance_of_kind(self.disturbance, self.disturbance_size)  # a bad size: one line
        check_arm_stiffness(self.arm_stiffness, "--arm-stiffness")
        check_grasp_shift(self.grasp_shift_m, "--grasp-shift")
        check_count(self.execute, "--execute", maximum=MAX_EXECUTE)
        if self.shifts is not None:
            from safediff_core.sim.domains import SHIFT_GROUPS

            object.__setattr__(self, "shifts", tuple(self.shifts))
            unknown = set(self.shifts) - set(SHIFT_GROUPS)
            if unknown:
                raise ConfigError(f"unknown shift group(s) {sorted(unknown)}: choose from {', '.join(SHIFT_GROUPS)}")

    @property
    def calm(self) -> bool:
        return self.disturbance is None

    def replace(self, **changes: Any) -> Regime:
        """This regime with ``changes`` (an axis point of a study is an edit of a regime)."""
        return dataclasses.replace(self, **changes)

    def disturbance_config(self) -> DisturbanceConfig | None:
        """The disturbance's physics at its size, or ``None`` when calm."""
        return None if self.calm else disturbance_of_kind(self.disturbance, self.disturbance_size)

    def check_split(self, split: str) -> None:
        """One line where this regime cannot run on ``split`` (shifts on a split outside the real proxy)."""
        if self.shifts is not None and get_split(split).domain != "real_proxy":
            raise ConfigError(f"shifts apply to the real-proxy splits only, not {split!r}")

    def env_config(self, split: str, *, render: bool = True, image_size: int | None = None) -> EnvConfig:
        """The environment that runs ``split``'s scenarios in this regime: the split's domain (or only its
        named shifts) and doors, the disturbance, the arm and the grasp; no camera unless ``render``."""
        self.check_split(split)
        scenarios = get_split(split)
        disturbance = self.disturbance_config()
        if self.shifts is None:
            env = scenarios.env_config(render=render, image_size=image_size, disturbance=disturbance)
        else:
            from safediff_core.sim.domains import partial_domain

            domain = partial_domain(self.shifts)
            env = domain.env_config(scenarios.doors, render=render, image_size=image_size, disturbance=disturbance)
        env = env.with_arm_stiffness(self.arm_stiffness)
        return dataclasses.replace(env, grasp_shift_m=self.grasp_shift_m) if self.grasp_shift_m else env

    def changes(self) -> list[tuple[str, Any]]:
        """(field, value) of every field that differs from the calm task, in the order of the fields."""
        return [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self) if getattr(self, f.name) != f.default]

    def record(self) -> dict:
        """The regime as results store it: each field that differs from the calm task, under the names
        ``metrics.json`` has always used (``disturbance_kind`` for the kind, ``shifts`` as a list)."""
        names = {"disturbance": "disturbance_kind"}
        return {names.get(k, k): list(v) if k == "shifts" else v for k, v in self.changes()}

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> Regime:
        """The regime :meth:`record` wrote (its keys; other keys are not the regime's and are refused)."""
        fields = dict(record)
        kind = fields.pop("disturbance_kind", None)
        unknown = set(fields) - {f.name for f in dataclasses.fields(cls)} - {"disturbance"}
        if unknown:
            raise ConfigError(f"not a regime's record: unknown key(s) {sorted(unknown)}")
        if "shifts" in fields:
            fields["shifts"] = tuple(fields["shifts"])
        return cls(disturbance=kind, **fields)

    def describe(self) -> str:
        """A few words a log line or a checkpoint's ``selected_by`` can carry ("" for the calm task)."""
        return ", ".join(_SPELLED[k][1](v) for k, v in self.changes())

    def options(self, prefix: str = "") -> list[str]:
        """The command-line options that name this regime (:meth:`add_arguments`'s), for a recorded command."""
        return [f"--{prefix}{_SPELLED[k][0](v)}" for k, v in self.changes()]

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser, prefix: str = "", what: str = "") -> None:
        """This regime's options on a command (``prefix``: e.g. ``rollout-`` on ``train``, whose regime
        is its validation rollouts'; ``what`` says whose conditions they set in the help)."""
        lean = disturbance_of_kind(DEFAULT_KIND)
        lean_size = f"{getattr(lean, SIZE_FIELDS[DEFAULT_KIND]):g} {SIZE_UNITS[SIZE_FIELDS[DEFAULT_KIND]]}"
        who = f" ({what})" if what else ""
        group = parser.add_argument_group(f"regime{who}")
        group.add_argument(
            f"--{prefix}disturbance",
            action="store_true",
            help=f"the periodic 1.5 Hz disturbance of the default kind ({DEFAULT_KIND}, {lean_size})",
        )
        group.add_argument(
            f"--{prefix}disturbance-kind",
            default=None,
            help=f"a disturbance of this kind instead: one of {', '.join(DISTURBANCE_KINDS)}",
        )
        group.add_argument(
            f"--{prefix}disturbance-size",
            type=float,
            default=None,
            help="the disturbance's size in its kind's unit (jump m, push N s, lean N); default: calibrated",
        )
        group.add_argument(
            f"--{prefix}arm-stiffness",
            type=float,
            default=None,
            help=f"mean of the arm's impedance stiffness, N/m (default {PAPER_ARM_STIFFNESS:g}, the paper's)",
        )
        group.add_argument(
            f"--{prefix}grasp-shift",
            type=float,
            default=0.0,
            help=f"where the fingers hold each handle along the panel from its centre, m (|x| <= "
            f"{MAX_GRASP_SHIFT_M:g}, + away from the hinge; default 0)",
        )
        group.add_argument(
            f"--{prefix}execute",
            type=int,
            default=1,
            help=f"planned states executed per plan, 1..{MAX_EXECUTE} (default 1: replan every tick)",
        )
        group.add_argument(
            f"--{prefix}shifts",
            nargs="*",
            default=None,
            metavar="GROUP",
            help="real-proxy splits: only these groups of the proxy's shifts (none: the main simulator)",
        )

    @classmethod
    def from_arguments(cls, args: argparse.Namespace, prefix: str = "") -> Regime:
        """The regime the options of :meth:`add_arguments` name."""

        def value(name: str) -> Any:
            return getattr(args, (prefix + name).replace("-", "_"))

        kind = value("disturbance-kind")
        if kind is None and value("disturbance"):
            kind = DEFAULT_KIND
        return cls(
            disturbance=kind,
            disturbance_size=value("disturbance-size"),
            arm_stiffness=value("arm-stiffness"),
            grasp_shift_m=value("grasp-shift"),
            execute=value("execute"),
            shifts=value("shifts"),
        )


_SPELLED: dict[str, tuple[Callable[[Any], str], Callable[[Any], str]]] = {
    "disturbance": (lambda v: f"disturbance-kind {v}", lambda v: f"under the {v} disturbance"),
    "disturbance_size": (lambda v: f"disturbance-size {v:g}", lambda v: f"of size {v:g}"),
    "arm_stiffness": (lambda v: f"arm-stiffness {v:g}", lambda v: f"arm stiffness {v:g} N/m"),
    "grasp_shift_m": (lambda v: f"grasp-shift {v:g}", lambda v: f"grasp shifted {v * 1000:+g} mm along the handle"),
    "execute": (lambda v: f"execute {v}", lambda v: f"{v} planned states executed per plan"),
    "shifts": (
        lambda v: " ".join(["shifts", *(f"'{group}'" for group in v)]),
        lambda v: f"real-proxy shifts {', '.join(v) or 'none'}",
    ),
}
"""Each field as an option (:meth:`Regime.options`) and in words (:meth:`Regime.describe`)."""

CALM = Regime()
"""The paper's task: no disturbance, the paper's arm, the handle's centre, replanning every tick."""
LEAN = Regime(disturbance=DEFAULT_KIND)
"""The paper's second question as this project poses it: the default disturbance (the 25 N lean on the
arm at 1.5 Hz), everything else the calm task."""

"""The exercise table and :func:`grade`: run one exercise's checks on a student's function, with partial
credit per check and the package's own reference disabled while the student's function runs."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

from safediff_core.errors import ConfigError
from safediff_core.exercises import checks
from safediff_core.exercises.guard import ReferenceCalled, copied_references, guarded


@dataclass(frozen=True)
class Exercise:
    """One graded exercise: where it is, what it asks, what it is worth, how it is checked."""

    key: str
    """``NN.name``: the notebook's number and the function the student writes."""
    notebook: str
    task: str
    points: int
    check: Callable[[Callable, checks.Case], None]
    """Runs the cases, each a ``with case(what, points):`` block (:class:`CheckRun`)."""
    references: tuple[str, ...] = ()
    """The package's (or a library's) implementations of the same thing (``module:attribute``), disabled
    while the student's function runs (:mod:`safediff_core.exercises.guard`)."""

    @property
    def function(self) -> str:
        """The name of the function the student writes."""
        return self.key.split(".", 1)[1]


EXERCISES: dict[str, Exercise] = {
    e.key: e
    for e in (
        Exercise(
            "00.harmful_force",
            "00_overview",
            "the harmful force |F - (F . t) t| of each force against its unit arc tangent",
            2,
            checks.check_harmful_force,
            ("safediff_core.sim.arc:decompose_force",),
        ),
        Exercise(
            "01.perturbation_offset",
            "01_dataset",
            "the demonstrator's target offset: decaying perturbation cycles orthogonal to the arc",
            2,
            checks.check_perturbation_offset,
            ("safediff_core.data.demonstrator:perturbation_offset",),
        ),
        Exercise(
            "02.ddim_step",
            "02_safediff",
            "one deterministic DDIM step (eta = 0) from a predicted clean plan",
            3,
            checks.check_ddim_step,
            ("diffusers:DDIMScheduler.step",),
        ),
        Exercise(
            "03.attention_weights",
            "03_tactile_ablation",
            "the cross-attention weights of Eq. 5: each planned step's softmax over the force tokens",
            2,
            checks.check_attention_weights,
            ("safediff_core.models.blocks:CrossAttention1d.forward",),
        ),
        Exercise(
            "04.bootstrap_interval",
            "04_benchmark",
            "the 95% percentile-bootstrap interval of a mean over scenarios",
            3,
            checks.check_bootstrap_interval,
            ("safediff_core.studies.table1:bootstrap_intervals",),
        ),
        Exercise(
            "05.recovery_time",
            "05_disturbance",
            "seconds from an impulse until the harmful force is back under a threshold",
            2,
            checks.check_recovery_time,
            ("safediff_core.studies.disturbance:recovery_times",),
        ),
        Exercise(
            "06.measured_forces",
            "06_sim_to_real",
            "the real-proxy force sensor: a late reading plus bias and drift",
            2,
            checks.check_measured_forces,
            ("safediff_core.sim.force_sensor:ForceSensor.measure",),
        ),
        Exercise(
            "07.dagger_aggregate",
            "07_onpolicy",
            "one DAgger aggregation: the expert's labels at the states the policy visited",
            2,
            checks.check_dagger_aggregate,
        ),
        Exercise(
            "08.claim_verdict",
            "08_results",
            "whether a claim holds, and clearly: the paired bootstrap interval of the difference",
            2,
            checks.check_claim_verdict,
            (
                "safediff_core.studies.table1:compare_methods",
                "safediff_core.studies.table1:claim_verdict",
                "safediff_core.studies.table1:paired_differences",
            ),
        ),
    )
}
"""Every graded exercise, in course order."""


@dataclass(frozen=True)
class CaseResult:
    """One check of an exercise: what it tests, the points it earned of those it is worth, and why not."""

    what: str
    earned: float
    points: float
    message: str = ""

    def describe(self) -> str:
        """The failure as a student reads it: the check's hint, led by what it tests unless it says so."""
        return self.message if self.message.startswith(self.what) else f"{self.what}: {self.message}"


@dataclass
class CheckRun:
    """The cases of one exercise on one function. Calling it opens a case (``with run(what, points):``):
    the case earns its points when its block runs through; an ``AssertionError`` (a wrong answer, with
    its hint), a stub's ``NotImplementedError`` or any other exception from the student's code earns
    nothing and is recorded, and the next case runs."""

    cases: list[CaseResult] = field(default_factory=list)

    @contextmanager
    def __call__(self, what: str, points: float) -> Iterator[None]:
        try:
            yield
        except NotImplementedError:
            self.cases.append(CaseResult(what, 0.0, points, "not attempted"))
        except (AssertionError, ReferenceCalled) as err:
            self.cases.append(CaseResult(what, 0.0, points, str(err) or "the check failed"))
        except Exception as err:  # noqa: BLE001 - the student's code may raise anything; name it
            self.cases.append(CaseResult(what, 0.0, points, f"your function raised {type(err).__name__}: {err}"))
        else:
            self.cases.append(CaseResult(what, points, points))


@dataclass(frozen=True)
class GradeResult:
    key: str
    earned: float
    points: int
    message: str
    cases: tuple[CaseResult, ...] = ()

    def __str__(self) -> str:
        mark = "correct" if self.earned == self.points else "not yet"
        lines = [f"{self.key}: {mark}, {self.earned:g}/{self.points} points. {self.message}".rstrip()]
        if self.message.endswith("checks pass."):
            lines += [f"  - {c.describe()}" for c in self.cases if c.earned < c.points]
        return "\n".join(lines)


def zero(key: str, message: str) -> GradeResult:
    """No points for exercise ``key``, and why."""
    return GradeResult(key, 0.0, EXERCISES[key].points, message)


def copied_message(names: list[str]) -> str:
    """What a student whose function carries a reference's code is told."""
    listed = ", ".join(sorted({name.split(":")[-1] for name in names}))
    return f"Your code carries the package's own {listed} (its code copied): write the computation yourself."


def grade(key: str, function: Callable, verbose: bool = True) -> GradeResult:
    """Grade ``function`` against exercise ``key``; prints the result unless ``verbose`` is false.

    Each check earns its own points (partial credit). A stub that still raises ``NotImplementedError``
    earns nothing and says so; a function that calls the exercise's reference (the package's own
    implementation, disabled while it runs) or carries its code earns nothing, whatever it returned,
    and is told why.
    """
    if key not in EXERCISES:
        raise ConfigError(f"no exercise {key!r}: choose one of {', '.join(EXERCISES)}")
    exercise = EXERCISES[key]
    copies = copied_references([function], exercise.references)
    if copies:
        result = GradeResult(key, 0.0, exercise.points, copied_message(copies))
        if verbose:
            print(result)
        return result
    run, called = CheckRun(), []
    exercise.check(guarded(function, exercise.references, called), run)
    earned = sum(c.earned for c in run.cases)
    if called:
        names = ", ".join(sorted({name.split(":")[-1] for name in called}))
        earned, message = 0.0, f"Your function calls the package's own {names}: write the computation yourself."
    elif earned == 0 and any(c.message == "not attempted" for c in run.cases):
        message = "Not attempted: replace the stub's raise with your code."
    elif earned < exercise.points:
        message = f"{sum(c.earned == c.points for c in run.cases)} of {len(run.cases)} checks pass."
    else:
        message = ""
    result = GradeResult(key, round(earned, 6), exercise.points, message, tuple(run.cases))
    if verbose:
        print(result)
    return result

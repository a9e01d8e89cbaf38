"""The exercise table and :func:`grade`: run one exercise's check on a student's function."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from safediff_core.errors import ConfigError
from safediff_core.exercises import checks


@dataclass(frozen=True)
class Exercise:
    """One graded exercise: where it is, what it asks, what it is worth, how it is checked."""

    key: str
    """``NN.name``: the notebook's number and the function the student writes."""
    notebook: str
    task: str
    points: int
    check: Callable[[Callable], None]
    """Raises ``AssertionError`` (with a hint) when the function is wrong, returns when it is right."""


EXERCISES: dict[str, Exercise] = {
    e.key: e
    for e in (
        Exercise(
            "00.harmful_force",
            "00_overview",
            "the harmful force |F - (F . t) t| of each force against its unit arc tangent",
            2,
            checks.check_harmful_force,
        ),
        Exercise(
            "01.perturbation_offset",
            "01_dataset",
            "the demonstrator's target offset: decaying perturbation cycles orthogonal to the arc",
            2,
            checks.check_perturbation_offset,
        ),
        Exercise(
            "02.ddim_step",
            "02_safediff",
            "one deterministic DDIM step (eta = 0) from a predicted clean plan",
            3,
            checks.check_ddim_step,
        ),
        Exercise(
            "03.attention_weights",
            "03_tactile_ablation",
            "the cross-attention weights of Eq. 5: each planned step's softmax over the force tokens",
            2,
            checks.check_attention_weights,
        ),
        Exercise(
            "04.bootstrap_interval",
            "04_benchmark",
            "the 95% percentile-bootstrap interval of a mean over scenarios",
            3,
            checks.check_bootstrap_interval,
        ),
        Exercise(
            "05.recovery_time",
            "05_disturbance",
            "seconds from an impulse until the harmful force is back under a threshold",
            2,
            checks.check_recovery_time,
        ),
        Exercise(
            "06.measured_forces",
            "06_sim_to_real",
            "the real-proxy force sensor: a late reading plus bias and drift",
            2,
            checks.check_measured_forces,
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
            "whether a claim holds, and whether it holds clearly (95% intervals apart)",
            1,
            checks.check_claim_verdict,
        ),
    )
}
"""Every graded exercise, in course order."""


@dataclass(frozen=True)
class GradeResult:
    key: str
    earned: int
    points: int
    message: str

    def __str__(self) -> str:
        mark = "correct" if self.earned == self.points else "not yet"
        return f"{self.key}: {mark}, {self.earned}/{self.points} points. {self.message}"


def grade(key: str, function: Callable, verbose: bool = True) -> GradeResult:
    """Grade ``function`` against exercise ``key``; prints the result unless ``verbose`` is false.

    A stub that still raises ``NotImplementedError`` earns nothing and says so; so does a function that
    raises anything else (the error is named, so the student sees where their code broke).
    """
    if key not in EXERCISES:
        raise ConfigError(f"no exercise {key!r}: choose one of {', '.join(EXERCISES)}")
    exercise = EXERCISES[key]
    try:
        exercise.check(function)
    except NotImplementedError:
        result = GradeResult(key, 0, exercise.points, "Not attempted: replace the stub's raise with your code.")
    except AssertionError as err:
        result = GradeResult(key, 0, exercise.points, str(err) or "The check failed.")
    except Exception as err:  # noqa: BLE001 - the student's code may raise anything; name it
        result = GradeResult(key, 0, exercise.points, f"Your function raised {type(err).__name__}: {err}")
    else:
        result = GradeResult(key, exercise.points, exercise.points, "")
    if verbose:
        print(result)
    return result

"""Predict, then run: a student states a guess in a cell before a result, and :func:`reveal` compares it
with what the run measured, after the run.

Stating a prediction before seeing the answer is what makes a result teach (the student finds out
which part of their model of the system was wrong); revealing it in a cell of its own, after the run,
keeps the answer out of sight until then. A guess left at ``None`` is answered with the measurement
alone, so a notebook run end to end (papermill, the tests) never stops at a prompt.
"""

from __future__ import annotations


def reveal(question: str, guess, measured, tolerance: float | None = None) -> bool | None:
    """Print the measured answer to ``question`` beside the student's ``guess`` and whether it was right.

    ``guess`` and ``measured`` are compared for equality (a yes/no or a choice), or within
    ``tolerance`` when it is given (a number). Returns whether the guess was right, ``None`` when there
    was none.
    """
    shown = f"{measured:.3g}" if isinstance(measured, float) else str(measured)
    if guess is None:
        print(f"{question} Measured: {shown}. (Set your prediction in the cell above before running, next time.)")
        return None
    if tolerance is not None:
        right = abs(float(guess) - float(measured)) <= tolerance
        within = f" (within {tolerance:g})"
    else:
        right, within = bool(guess == measured), ""
    verdict = "right" if right else "not what happened"
    print(f"{question} You predicted {guess}; measured {shown}: {verdict}{within}.")
    return right

"""A numba function called past its dispatcher gives the dispatcher's results, and never reads an
argument as a type it was not compiled for."""

from __future__ import annotations

import numpy as np
from numba import njit

from safediff_core.utils.compiled import Precompiled


@njit(cache=False)
def _weighted(values, scale, weights):
    total = 0.0
    for i in range(len(values)):
        total += values[i] * weights[i]
    return total * scale


def test_the_entry_gives_the_dispatchers_result_and_other_types_go_through_the_dispatcher():
    weights = np.array([0.5, 0.25, 0.125])
    call = Precompiled(_weighted, weights)
    tuples = (1.0, 2.0, 3.0)
    assert call(tuples, 2.0) == _weighted(tuples, 2.0, weights)
    assert call._entry is not None, "bound after its first call"
    assert call((0.1, 0.2, 0.3), 3.0) == _weighted((0.1, 0.2, 0.3), 3.0, weights), "the same bits"
    assert call((1, 2, 3), 2) == _weighted((1, 2, 3), 2, weights), "integer tuples: the dispatcher's own version"
    shorter = (1.0, 2.0)  # refused by the entry (TypeError before it runs), run by the dispatcher
    assert call(shorter, 1.0) == _weighted(shorter, 1.0, weights) == 1.0


def test_an_array_argument_never_goes_through_the_entry():
    weights = np.array([1.0, 1.0, 1.0])
    call = Precompiled(_weighted, weights)
    floats = np.array([1.0, 2.0, 3.0])
    assert call(floats, 1.0) == 6.0 and call._entry is None, "an array among the arguments: dispatcher only"
    integers = np.array([1, 2, 3])
    assert call(integers, 1.0) == 6.0, "an int array is not read as floats"
    assert call(floats[::-1], 1.0) == 6.0, "a reversed view is not read as contiguous"

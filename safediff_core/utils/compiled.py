"""A numba function called through the machine code of the argument types it last met.

A numba dispatcher resolves its arguments' types on every call before it runs the compiled code: at the
environment's 500 Hz, with a 7-joint Jacobian among the arguments, that resolution costs about as much
as the arithmetic. The types of those calls never change (PyBullet's tuples of floats), so
:class:`Precompiled` keeps the compiled entry of the types it last saw and calls it directly. The
compiled code is the dispatcher's own, so every result is the same to the bit.

The entry refuses scalars and tuples of other types (``TypeError``, before anything runs), but not every
array of another dtype, shape or layout: it would read such an array as the one it was compiled for.
So arrays enter only as the caller's own ``constants``, bound once; a call with an array among its
arguments always goes through the dispatcher, which checks it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


class Precompiled:
    """``function`` (a numba dispatcher) with its trailing arguments bound to ``constants``, called through
    the entry of the argument types it last met."""

    def __init__(self, function: Any, *constants: Any) -> None:
        self.function = function
        self.constants = constants
        self._entry: Callable | None = None

    def __call__(self, *args):
        if self._entry is not None:
            try:
                return self._entry(*args, *self.constants)
            except TypeError:  # arguments of other types: the dispatcher finds their version below
                pass
        full = (*args, *self.constants)
        result = self.function(*full)
        if any(isinstance(a, np.ndarray) for a in args):
            self._entry = None  # an array is read as compiled, unchecked: only the dispatcher may take it
        else:
            self._entry = self.function.overloads[tuple(self.function.typeof_pyval(a) for a in full)].entry_point
        return result

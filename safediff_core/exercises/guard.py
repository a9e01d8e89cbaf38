"""The package's own reference implementations, disabled while a student's function runs.

A graded exercise asks for something the package already computes (the harmful force of
``sim.arc.decompose_force``, diffusers' ``DDIMScheduler.step``). A stub that only calls that reference
would pass every check, so while the student's function runs each reference of its exercise raises
:class:`ReferenceCalled` instead. The swap is of the function's code object, not of a module
attribute: every alias (``from safediff_core.sim.arc import decompose_force as d``, a bound method
kept from before, ``getattr`` on the module) is the same function object, so none escapes. The checks
call the references between the student's calls, when they are restored.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from types import CodeType, FunctionType


class ReferenceCalled(Exception):  # noqa: N818 - a signal, like StopIteration, not an error of ours
    """Raised in place of a disabled reference; the grader scores the exercise 0 when one was raised."""

    calls: list[str] = []
    """Every reference called while disabled (cleared by :func:`references_disabled`)."""

    def __init__(self, name: str) -> None:
        super().__init__(f"the package's own {name} is disabled while your function runs: write it yourself")
        ReferenceCalled.calls.append(name)


def resolve_reference(name: str) -> FunctionType:
    """The plain Python function ``name`` names (``module:attribute.path``), unwrapped of decorators."""
    module, _, attribute = name.partition(":")
    target = importlib.import_module(module)
    for part in attribute.split("."):
        target = getattr(target, part)
    target = inspect.unwrap(target)
    if not isinstance(target, FunctionType):
        raise TypeError(f"{name} is a {type(target).__name__}, not a Python function: it cannot be disabled")
    if target.__code__.co_freevars:
        raise TypeError(f"{name} is a closure: its code cannot be swapped for the disabled one")
    return target


@cache
def _disabled_code(name: str) -> CodeType:
    """Code that raises :class:`ReferenceCalled` for ``name``, whatever the arguments. It runs with the
    reference's own globals, so it imports this module through the builtins every module has. Compiled
    once per reference: a check calls the student's function hundreds of times."""
    source = (
        "def disabled(*args, **kwargs):\n"
        f"    raise __import__({__name__!r}, fromlist=['ReferenceCalled']).ReferenceCalled({name!r})\n"
    )
    namespace: dict = {}
    exec(compile(source, f"<disabled {name}>", "exec"), namespace)  # noqa: S102 - our own constant source
    return namespace["disabled"].__code__


@contextmanager
def references_disabled(names: tuple[str, ...]) -> Iterator[list[str]]:
    """Within the block every function of ``names`` raises :class:`ReferenceCalled`; yields the list of
    those called (empty when the student wrote their own). The code objects are restored on exit,
    whatever happened inside."""
    functions = [resolve_reference(name) for name in names]
    originals = [function.__code__ for function in functions]
    ReferenceCalled.calls = []
    try:
        for name, function in zip(names, functions, strict=True):
            function.__code__ = _disabled_code(name)
        yield ReferenceCalled.calls
    finally:
        for function, code in zip(functions, originals, strict=True):
            function.__code__ = code


def guarded(function: Callable, names: tuple[str, ...], called: list[str]) -> Callable:
    """``function`` with the references of ``names`` disabled during each of its calls; every reference
    it called is appended to ``called``."""

    def call(*args, **kwargs):
        with references_disabled(names) as calls:
            try:
                return function(*args, **kwargs)
            finally:
                called.extend(calls)

    return call

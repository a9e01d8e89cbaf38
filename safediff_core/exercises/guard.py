"""The package's own reference implementations, disabled while a student's function runs.

A graded exercise asks for something the package already computes (the harmful force of
``sim.arc.decompose_force``, diffusers' ``DDIMScheduler.step``). A stub that only calls that reference
would pass every check, so while the student's function runs each reference of its exercise raises
:class:`ReferenceCalled` instead. The swap is of the function's code object, not of a module
attribute: every alias (``from safediff_core.sim.arc import decompose_force as d``, a bound method
kept from before, ``getattr`` on the module) is the same function object, so none escapes. The checks
call the references between the student's calls, when they are restored.

Two routes around the swap are closed too. The grader runs the whole exercise cell with the references
disabled, so a cell that copies a reference's code object at its top level copies the disabled one.
And a function that carries a reference's code by content (its source copied, re-compiled, or the
module reloaded: a new object with the same bytecode) is found by :func:`copied_references`.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from collections.abc import Callable, Iterable, Iterator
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


def _reference_contents(names: tuple[str, ...]) -> dict[tuple, str]:
    """Content -> name of every reference of ``names`` and of its disabled stand-in (read while restored)."""
    wanted: dict[tuple, str] = {}
    for name in names:
        wanted[_content(resolve_reference(name).__code__)] = name
        wanted.setdefault(_content(_disabled_code(name)), name)
    return wanted


def guarded(function: Callable, names: tuple[str, ...], called: list[str]) -> Callable:
    """``function`` with the references of ``names`` disabled during each of its calls; every reference
    it called, and every reference whose code ran during the call by content (a copy however it was
    made: watched with ``sys.setprofile`` while the function runs), is appended to ``called``."""
    wanted = _reference_contents(names)
    known: dict[CodeType, str | None] = {}

    def watch(frame, event, arg) -> None:
        if event == "call":
            code = frame.f_code
            if code not in known:
                known[code] = wanted.get(_content(code))
            if known[code] is not None:
                called.append(known[code])

    def call(*args, **kwargs):
        previous = sys.getprofile()
        with references_disabled(names) as calls:
            sys.setprofile(watch)
            try:
                return function(*args, **kwargs)
            finally:
                sys.setprofile(previous)
                called.extend(calls)

    return call


def _code_tree(code: CodeType) -> Iterator[CodeType]:
    yield code
    for constant in code.co_consts:
        if isinstance(constant, CodeType):
            yield from _code_tree(constant)


def _content(code: CodeType) -> tuple:
    """What a copy keeps whatever its origin: the bytecode, the names it uses, its arguments."""
    return (code.co_code, code.co_names, code.co_varnames, code.co_argcount, code.co_kwonlyargcount)


def _functions_in(values: Iterable[object], depth: int = 3) -> Iterator[FunctionType]:
    """The functions among ``values``, in containers, classes, bound methods, defaults and closures
    (``depth`` levels down)."""
    for value in values:
        value = getattr(value, "__func__", value)  # a bound method's function
        inner: list[object] = []
        if isinstance(value, FunctionType):
            yield value
            inner += [*(value.__defaults__ or ()), *(value.__kwdefaults__ or {}).values()]
            inner += [cell.cell_contents for cell in value.__closure__ or () if _filled(cell)]
        elif isinstance(value, type):
            inner += list(vars(value).values())
        elif isinstance(value, dict):
            inner += list(value.values())
        elif isinstance(value, list | tuple | set | frozenset):
            inner += list(value)
        if inner and depth > 0:
            yield from _functions_in(inner, depth - 1)


def _filled(cell) -> bool:
    try:
        cell.cell_contents  # noqa: B018 - an empty cell raises
    except ValueError:
        return False
    return True


def copied_references(values: Iterable[object], names: tuple[str, ...]) -> list[str]:
    """The references of ``names`` whose code a function found among ``values`` (a function, a bound
    method, a class's methods, what containers, defaults and closures hold) or one nested in it
    carries, compared by content: bytecode, names and arguments, so a copy compiled anew is found as
    well as the code object itself (or its disabled stand-in). Called while the references are restored."""
    wanted = _reference_contents(names)
    found = {
        wanted[_content(code)]
        for function in _functions_in(values)
        for code in _code_tree(function.__code__)
        if _content(code) in wanted
    }
    return sorted(found)

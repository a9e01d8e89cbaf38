"""A process pool that survives its workers: a worker that dies is reported, the rest still finish.

``multiprocessing.Pool`` hangs forever when a worker is killed (a segfault in the simulator, the
OOM killer). ``concurrent.futures`` notices (``BrokenProcessPool``) but fails every pending task
with it. :func:`map_resilient` keeps at most ``workers`` tasks in flight, so after a break only
those few are suspects; each suspect is rerun alone in a fresh one-worker pool, which either
gives its result or names it as the crasher, and the remaining tasks continue in a new pool.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class TaskOutcome:
    """The result of one task, or why it has none."""

    index: int
    result: Any = None
    crashed: str | None = None
    """Set when the worker process running this task died."""


def map_resilient(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    workers: int,
    initializer: Callable[..., None] | None = None,
    initargs: tuple = (),
    on_done: Callable[[TaskOutcome], None] | None = None,
) -> list[TaskOutcome]:
    """``fn`` over ``items`` in ``workers`` spawned processes; outcomes in the order of ``items``.

    ``fn`` should catch its own exceptions (an exception it raises is re-raised here); only the
    death of a worker process is turned into a ``crashed`` outcome.
    """
    context = mp.get_context("spawn")

    def pool(n: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(n, mp_context=context, initializer=initializer, initargs=initargs)

    outcomes: dict[int, TaskOutcome] = {}

    def finish(outcome: TaskOutcome) -> None:
        outcomes[outcome.index] = outcome
        if on_done is not None:
            on_done(outcome)

    queue = deque(range(len(items)))
    while queue:
        suspects: list[int] = []
        with pool(workers) as executor:
            in_flight: dict = {}
            try:
                while queue or in_flight:
                    while queue and len(in_flight) < workers:
                        index = queue.popleft()
                        in_flight[executor.submit(fn, items[index])] = index
                    done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                    for future in done:
                        index = in_flight[future]
                        result = future.result()
                        del in_flight[future]
                        finish(TaskOutcome(index, result))
            except BrokenProcessPool:
                suspects = sorted(in_flight.values())
        if suspects:
            LOG.warning(
                "a worker process died with tasks %s in flight; rerunning each alone to find the one that kills it",
                suspects,
            )
        for index in suspects:
            with pool(1) as alone:
                try:
                    finish(TaskOutcome(index, alone.submit(fn, items[index]).result()))
                    LOG.warning("task %d succeeded when rerun alone (its first worker was killed or crashed)", index)
                except BrokenProcessPool:
                    finish(TaskOutcome(index, crashed="the worker process died (killed or crashed) running this task"))
    return [outcomes[i] for i in range(len(items))]

"""Where a sweep's tasks run: worker processes on this machine, or the workers of a Dask cluster.

Every sweep (``generate``, ``evaluate``, the seed table) hands its tasks to an :class:`Executor` and
writes their results itself, atomically, as they come back; the executor only runs them. Two exist:

- :class:`LocalExecutor`: ``workers`` spawned processes on this machine
  (:func:`~safediff_core.utils.parallel.map_resilient`: a worker that dies is found and reported).
- :class:`DaskExecutor`: the workers of the ``dask.distributed`` scheduler at ``tcp://HOST:PORT``.
  Dask reruns the tasks of a worker that dies elsewhere (up to its ``allowed-failures``), places each
  task where its resources are free and steals work from busy workers; nothing here re-implements
  that. ``distributed`` is imported only when an executor for a scheduler is built.

A task is ``fn(state, item)``: ``state`` comes from the sweep's :class:`WorkerSetup` (the simulator
and the model an evaluation needs), built once per worker process and kept there for the next task
of the same set-up, as the local pool's initializer does. A task that needs several CPU threads (a
training run) says so with ``threads``: on a cluster it claims that many units of the worker resource
``threads`` (workers declare theirs with ``dask worker ADDR --resources threads=N``), so two such tasks
never share a worker's cores, and it runs with the same thread count as it does locally (the same
weights).
"""

from __future__ import annotations

import hashlib
import logging
import pickle
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol

from safediff_core.errors import ClusterLost, ConfigError
from safediff_core.utils.inputs import parse_scheduler, reach_scheduler
from safediff_core.utils.parallel import TaskOutcome, map_resilient
from safediff_core.utils.provenance import machine_description

RESOURCE = "threads"
"""The Dask worker resource a task claims, one unit per CPU thread it runs."""

CLUSTER_EXTRA = "pip install 'safediff[cluster]'"


@dataclass(frozen=True)
class WorkerSetup:
    """State a worker process builds once and passes to every task of a sweep: ``build(*args)``;
    ``close(state)`` when the worker moves on to another set-up or shuts down."""

    build: Callable[..., Any]
    args: tuple = ()
    close: Callable[[Any], None] | None = None
    token: str = field(init=False)
    """Identifies the set-up across processes (a digest of its pickle): a worker holding the state of
    this token reuses it."""

    def __post_init__(self) -> None:
        digest = hashlib.sha256(pickle.dumps((self.build, self.args, self.close))).hexdigest()[:16]
        object.__setattr__(self, "token", digest)


class Executor(Protocol):
    """Runs ``fn`` over ``items`` and returns the outcomes in the order of ``items``."""

    def map(
        self,
        fn: Callable[[Any, Any], Any],
        items: Sequence[Any],
        setup: WorkerSetup | None = None,
        threads: int = 1,
        on_done: Callable[[TaskOutcome], None] | None = None,
    ) -> list[TaskOutcome]: ...

    def describe(self) -> dict:
        """Where the tasks ran, for the results' provenance (every machine named)."""
        ...

    def close(self) -> None: ...


# --- the state a worker process keeps between tasks --------------------------------------------

_held: dict[int, tuple[str, Any, WorkerSetup]] = {}
"""Per thread of a worker process: (token, state, set-up) of the set-up it last built."""
_held_lock = threading.Lock()


def state_for(setup: WorkerSetup | None) -> Any:
    """This thread's state for ``setup``, built on first use; a thread moving to another set-up closes
    its previous one (one evaluation's environments at a time, whatever ran before)."""
    if setup is None:
        return None
    thread = threading.get_ident()
    with _held_lock:
        held = _held.get(thread)
    if held is not None and held[0] == setup.token:
        return held[1]
    if held is not None and held[2].close is not None:
        held[2].close(held[1])
    state = setup.build(*setup.args)
    with _held_lock:
        _held[thread] = (setup.token, state, setup)
    return state


def _install(setup: WorkerSetup | None) -> None:
    """The local pool's initializer: build the state before the first task."""
    state_for(setup)


def _call(fn: Callable[[Any, Any], Any], setup: WorkerSetup | None, item: Any) -> Any:
    return fn(state_for(setup), item)


# --- this machine -------------------------------------------------------------------------------


@dataclass(frozen=True)
class LocalExecutor:
    """``workers`` spawned processes on this machine, each with one thread per task unless told."""

    workers: int

    def map(
        self,
        fn: Callable[[Any, Any], Any],
        items: Sequence[Any],
        setup: WorkerSetup | None = None,
        threads: int = 1,
        on_done: Callable[[TaskOutcome], None] | None = None,
    ) -> list[TaskOutcome]:
        return map_resilient(partial(_call, fn, setup), items, self.workers, _install, (setup,), on_done=on_done)

    def describe(self) -> dict:
        return {"kind": "local", "workers": self.workers, "machines": [machine_description()]}

    def close(self) -> None:
        """Nothing outlives :meth:`map` here: its pool is shut down when the map returns."""


# --- a Dask cluster -----------------------------------------------------------------------------


class DaskExecutor:
    """The workers of the Dask scheduler at ``address`` (checked and reached first: one line if it is
    malformed or nothing answers). Use as a context manager, or call :meth:`close`."""

    def __init__(self, address: str, option: str = "--scheduler") -> None:
        reach_scheduler(address, option=option)
        try:
            from distributed import Client
        except ImportError as err:
            raise ConfigError(f"{option} needs Dask, which is not installed: {CLUSTER_EXTRA}") from err
        self.address = parse_scheduler(address, option).url
        self.client = Client(self.address, timeout="10s")
        self._lost = False

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._lost:  # the client's reconnection, cancelled by this close, would log its traceback
            quiet = logging.getLogger("distributed.client")
            level = quiet.level
            quiet.setLevel(logging.CRITICAL)
            try:
                self.client.close()
            finally:
                quiet.setLevel(level)
        else:
            self.client.close()

    def _resources(self, threads: int) -> dict[str, int] | None:
        """The resources a task of ``threads`` threads claims: none on workers that declare none (a
        one-thread task then takes one of a worker's ``--nthreads`` slots); a task of several threads
        needs a worker that declares at least as many."""
        declared = [w.get("resources", {}).get(RESOURCE, 0) for w in self.client.scheduler_info()["workers"].values()]
        if any(declared):
            if max(declared) < threads:
                raise ConfigError(
                    f"a task here runs {threads} threads, but no worker of {self.address} declares that many "
                    f"(largest: {max(declared):g}); start one with `dask worker {self.address} --nthreads 1 "
                    f"--resources {RESOURCE}={threads}`"
                )
            return {RESOURCE: threads}
        if threads > 1:
            raise ConfigError(
                f"a task here runs {threads} threads, and the workers of {self.address} declare no "
                f"`{RESOURCE}` resource to claim them; start them with `dask worker {self.address} "
                f"--nthreads 1 --resources {RESOURCE}={threads}`"
            )
        return None

    def map(
        self,
        fn: Callable[[Any, Any], Any],
        items: Sequence[Any],
        setup: WorkerSetup | None = None,
        threads: int = 1,
        on_done: Callable[[TaskOutcome], None] | None = None,
    ) -> list[TaskOutcome]:
        from distributed import as_completed
        from distributed.client import FutureCancelledError
        from distributed.scheduler import KilledWorker

        if not items:
            return []
        futures = self.client.map(
            partial(_call, fn, setup), list(items), pure=False, resources=self._resources(threads)
        )
        index = {future.key: i for i, future in enumerate(futures)}
        outcomes: dict[int, TaskOutcome] = {}
        for future in as_completed(futures):
            i = index[future.key]
            try:
                outcome = TaskOutcome(i, future.result())
            except KilledWorker as err:  # Dask reran it on other workers and they died too
                outcome = TaskOutcome(i, crashed=f"every worker that ran this task died ({err})")
            except FutureCancelledError as err:  # the client lost the scheduler: every future is cancelled
                self._lost = True
                raise ClusterLost(
                    f"the scheduler {self.address} went away with {len(items) - len(outcomes)} of {len(items)} "
                    f"tasks unfinished ({getattr(err, 'reason', None) or err}); nothing written is lost: run the "
                    "same command again, on a cluster or without --scheduler, and it resumes from what was written"
                ) from None
            outcomes[i] = outcome
            if on_done is not None:
                on_done(outcome)
        return [outcomes[i] for i in range(len(items))]

    def describe(self) -> dict:
        workers = self.client.scheduler_info()["workers"]
        machines = self.client.run(machine_description)
        return {
            "kind": "dask",
            "scheduler": self.address,
            "workers": len(workers),
            "machines": [
                {"worker": address, "host": info.get("host"), **machines.get(address, {})}
                for address, info in sorted(workers.items())
            ],
        }


def executor_for(workers: int, scheduler: str | None) -> LocalExecutor | DaskExecutor:
    """The cluster at ``scheduler`` when one is named, else ``workers`` local processes."""
    return DaskExecutor(scheduler) if scheduler is not None else LocalExecutor(workers)

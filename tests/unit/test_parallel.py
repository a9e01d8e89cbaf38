"""The resilient process pool behind ``evaluate --workers N``."""

from __future__ import annotations

import os

from safediff_core.utils.parallel import map_resilient


def double_or_die(x: int) -> int:
    if x == 3:
        os._exit(1)  # a worker killed mid-task, as by a simulator segfault or the OOM killer
    return 2 * x


def test_a_dying_worker_is_reported_and_the_rest_finish():
    done = []
    outcomes = map_resilient(double_or_die, list(range(8)), workers=2, on_done=done.append)
    assert [o.index for o in outcomes] == list(range(8))
    assert outcomes[3].crashed is not None and outcomes[3].result is None
    assert [o.result for o in outcomes if o.index != 3] == [2 * i for i in range(8) if i != 3]
    assert all(o.crashed is None for o in outcomes if o.index != 3)
    assert sorted(o.index for o in done) == list(range(8))


def build_counter(start: int) -> dict:
    return {"pid": os.getpid(), "start": start, "tasks": 0}


def count_task(state: dict, x: int) -> tuple[int, int, int]:
    state["tasks"] += 1
    return state["pid"], state["start"] + x, state["tasks"]


def test_a_worker_builds_its_state_once_and_keeps_it_for_every_task():
    from safediff_core.utils.executor import LocalExecutor, WorkerSetup

    outcomes = LocalExecutor(2).map(count_task, list(range(10)), WorkerSetup(build_counter, (100,)))
    results = [o.result for o in outcomes]
    assert [value for _, value, _ in results] == [100 + x for x in range(10)], "outcomes in the order of items"
    by_process: dict[int, list[int]] = {}
    for pid, _, count in results:
        by_process.setdefault(pid, []).append(count)
    assert pid != os.getpid() and 1 <= len(by_process) <= 2
    for counts in by_process.values():  # one state per process, counting all its tasks: never rebuilt
        assert sorted(counts) == list(range(1, len(counts) + 1))


def test_a_set_up_is_known_again_by_its_arguments_not_its_object():
    from safediff_core.utils.executor import WorkerSetup

    assert WorkerSetup(build_counter, (1,)).token == WorkerSetup(build_counter, (1,)).token
    assert WorkerSetup(build_counter, (1,)).token != WorkerSetup(build_counter, (2,)).token

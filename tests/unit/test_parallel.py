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

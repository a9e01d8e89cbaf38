"""What the profiles (``plan_profile``, ``train_profile``) share: a median timing and the record they write.

Each record carries the commit and machine it was measured on, as every figure in ``benchmarks/results``
must, and is written atomically with its markdown table beside it.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

from safediff_core.utils.atomic import write_json_atomic, write_text_atomic
from safediff_core.utils.provenance import git_commit, machine_description


def median_ms(fn: Callable[[], object], repeats: int, warmup: bool = False) -> float:
    """Median wall time of ``fn`` over ``repeats`` calls, in milliseconds (after one untimed call if ``warmup``)."""
    if warmup:
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def write_measurement(out_path: Path, measure: Callable[[], dict], markdown: Callable[[dict], str]) -> dict:
    """Run ``measure``, write its figures with commit, machine and wall time to ``out_path`` (JSON) and
    ``markdown(record)`` beside it (``.md``); return the record. The output folder is made first, so
    minutes of measuring are never lost to a folder that did not exist."""
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    figures = measure()
    record = {
        "figures": figures,
        "git_commit": git_commit(),
        "machine": machine_description(),
        "wall_time_s": time.perf_counter() - start,
    }
    write_json_atomic(Path(out_path), record)
    write_text_atomic(Path(out_path).with_suffix(".md"), markdown(record))
    return record

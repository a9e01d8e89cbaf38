"""The one place that sets torch's CPU thread count.

The count changes speed, and on some kernels the order of a float reduction, so every caller names the
count it runs on: a scoped block for work in the caller's own process (:func:`torch_threads`), the
whole process for a worker the caller started (:func:`set_process_threads`). Loading a model sets
nothing.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def torch_threads(threads: int) -> Iterator[None]:
    """Run the block with ``threads`` torch threads, then restore the previous count."""
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def set_process_threads(threads: int) -> None:
    """Set the thread count of a process that exists to do one job (a pool worker, a benchmark run)."""
    import torch

    torch.set_num_threads(threads)

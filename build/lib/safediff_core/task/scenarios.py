"""Scenario sets: a scenario is fully defined by its seed and door id, so every method meets the
same doors with the same randomisation draws.

Seeds come from ``numpy.random.SeedSequence`` over (base seed, split, index), so scenario ``i`` of
a split never depends on how many scenarios are asked for, and splits never share seeds.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.task.splits import get_split


@dataclass(frozen=True)
class Scenario:
    """One episode to run: which door, and the seed of every random draw."""

    split: str
    index: int
    seed: int
    door_id: int


def _split_code(split: str) -> int:
    return zlib.crc32(split.encode())


def scenario_set(split: str, n: int, base_seed: int = 0) -> list[Scenario]:
    """The first ``n`` scenarios of ``split``.

    Test splits cycle through their doors in order (balanced coverage: with 12 unseen doors, 24
    scenarios meet each door twice); ``train`` draws its door uniformly from the seed, as the
    paper's "door type uniform over assets" (every split whose ``draw_doors`` is set).
    """
    spec = get_split(split)
    if n <= 0:
        raise ConfigError(f"number of episodes must be > 0, got {n}")
    doors = spec.doors
    out = []
    for i in range(n):
        seed = int(np.random.SeedSequence([base_seed, _split_code(split), i]).generate_state(1)[0])
        if spec.draw_doors:
            door = doors[int(np.random.default_rng(seed).integers(len(doors)))]
        else:
            door = doors[i % len(doors)]
        out.append(Scenario(split=split, index=i, seed=seed, door_id=int(door)))
    return out

"""What a demonstration is and what a shard stores of it: the record and the array schema.

Imports neither the simulator nor the planners, so reading a shard, building training windows or
importing a robot's recordings never loads PyBullet (a test keeps it so).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

FORMAT_VERSION = 5
"""Bumped whenever what a shard holds changes; older shards are refused, never misread. 3: every chunk
is stored, so a missing one is detected. 4: the demonstrations' perturbation cycles turn the
orientation too. 5: a SHA-256 of every array's values and of the episode records, verified on read."""

STEP_ARRAYS: dict[str, str] = {
    "images": "uint8",
    "states": "float32",
    "force_histories": "float32",
    "door_angles": "float32",
    "labels": "float32",
    "actions": "float32",
    "offsets": "float32",
    "harmful": "float32",
    "effective": "float32",
}
"""Per-step arrays of a shard and their dtypes (shapes in :class:`Demonstration`)."""


def array_digest(values: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and values: what a shard records of each array at write time
    and checks on every read, so a flipped byte, a truncated chunk or a rewritten array is refused
    instead of read as other data."""
    values = np.ascontiguousarray(values)
    digest = hashlib.sha256(f"{values.dtype.str}{values.shape}".encode())
    digest.update(values.data if values.size else b"")  # the buffer itself: no copy of the images
    return digest.hexdigest()


def records_digest(records: list[dict]) -> str:
    """SHA-256 of a shard's episode records as stored (JSON, keys sorted)."""
    return hashlib.sha256(json.dumps(records, sort_keys=True).encode()).hexdigest()


@dataclass
class Demonstration:
    """One recorded episode at the 10 Hz policy rate: what the planner saw, what it should plan,
    what was executed and what force that produced. ``T`` ticks, ``L`` label horizon."""

    params: Any
    """The episode's randomisation draw (a ``sim.randomization.EpisodeParams``; its fields are what a
    shard's episode record stores)."""
    images: np.ndarray  # (T, H, W, 3) uint8, the camera before the tick's action
    states: np.ndarray  # (T, 27) float32, robot state before the action
    force_histories: np.ndarray  # (T, K, 3) float32, force readings before the action
    door_angles: np.ndarray  # (T,) float32, rad, before the action
    labels: np.ndarray  # (T, L, 7) float32, the next L safe states (the training target)
    actions: np.ndarray  # (T, 7) float32, the executed (perturbed) target
    offsets: np.ndarray  # (T, 3) float32, perturbation offset included in the action, m
    harmful: np.ndarray  # (T,) float32, harmful force after the tick, N
    effective: np.ndarray  # (T,) float32, effective force after the tick, N
    failure: str | None = None
    meta: dict = field(default_factory=dict)

    @property
    def length(self) -> int:
        return len(self.states)

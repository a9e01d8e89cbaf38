"""Shared fixtures: one environment per test module (creating PyBullet clients is cheap but not free).

The lanes are folders: ``unit/`` (fast, in-process: ``make test-fast``), ``integration/`` (command-line
subprocesses, generation, training), ``notebooks/`` (every notebook at ``smoke``); each test gets its
lane's marker, so ``pytest -m unit`` selects the same tests as ``pytest tests/unit``.

``make test`` runs two pytest-xdist workers (``-n 2 --dist loadgroup``): the notebooks are one group,
executed in order on one worker (each reuses the datasets and runs of the ones before it), while the
other worker takes the integration and unit lanes; the notebooks are collected first so that their
chain, the longest, starts at once."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.sim.randomization import EpisodeParams

torch.set_num_threads(1)  # tiny models gain nothing from a second thread, and oversubscribed OpenMP stalls

LANES = ("unit", "integration", "notebooks")


def pytest_collection_modifyitems(items):
    for item in items:
        lane = next((part for part in item.path.parts if part in LANES), None)
        if lane is not None:
            item.add_marker("notebook" if lane == "notebooks" else lane)
        if lane == "notebooks":
            item.add_marker(pytest.mark.xdist_group("notebooks"))


MID_DOOR = 4
"""A seen door of middle size (handle radius about 0.43 m at scale 0.9)."""


@pytest.fixture(scope="module")
def env():
    environment = DoorOpeningEnv(EnvConfig(camera=None, handle_ft_sensor=True))
    yield environment
    environment.close()


def nominal_params(door_id: int = MID_DOOR, **changes) -> EpisodeParams:
    """The paper table's means, no offset and no perturbation: a reproducible reference episode."""
    params = EpisodeParams(
        door_id=door_id,
        scale=0.9,
        position_offset=(0.0, 0.0, 0.0),
        hinge_friction=5.5,
        hinge_stiffness=5.5,
        ee_stiffness=3000.0,
        ee_damping=100.0,
        light=0.5,
        perturbation_amplitudes=(),
        perturbation_decays=(),
        perturbation_directions=(),
        perturbation_starts=(),
    )
    return dataclasses.replace(params, **changes)

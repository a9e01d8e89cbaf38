"""The environment's Gymnasium id: ``gymnasium.make("safediff/DoorOpening-v0")`` once
:mod:`safediff_core.sim` is imported (or, without importing it first,
``gymnasium.make("safediff_core.sim:safediff/DoorOpening-v0")``). Keyword arguments of ``make`` go to
:class:`~safediff_core.sim.env.DoorOpeningEnv` (``config=EnvConfig(...)``)."""

from __future__ import annotations

ENV_ID = "safediff/DoorOpening-v0"


def register_env() -> None:
    """Register :data:`ENV_ID` (idempotent). The time limit is the environment's own (``truncated``
    after ``EnvConfig.max_ticks``), so no ``TimeLimit`` wrapper is added."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="safediff_core.sim.env:DoorOpeningEnv")

"""The scenario splits: one table says, for every split, which doors it draws from, which domain it
runs in, what it is for and how many scenarios a profile gives it.

Adding a split is one row of :data:`SPLITS`. Everything else (scenario seeds, the environment a
split runs in, the command line's choices, the profile's sizes, which split training validates on)
reads this table.

| split          | doors                   | domain     | role  | doors per scenario |
|----------------|-------------------------|------------|-------|--------------------|
| ``train``      | seen (45)               | sim        | train | drawn              |
| ``val``        | seen                    | sim        | val   | drawn              |
| ``test_seen``  | seen                    | sim        | test  | cycled             |
| ``test_unseen``| unseen (12)             | sim        | test  | cycled             |
| ``onpolicy``   | seen                    | sim        | extra | drawn              |
| ``proxy_train``| real-proxy seen (1)     | real_proxy | train | drawn              |
| ``proxy_val``  | real-proxy seen         | real_proxy | val   | drawn              |
| ``proxy_seen`` | real-proxy seen         | real_proxy | test  | cycled             |
| ``proxy_unseen``| real-proxy unseen (2)  | real_proxy | test  | cycled             |
| ``stress``     | stress (12)             | sim        | stress| cycled             |

``stress`` holds the doors outside the catalogue's ranges (``sim.doors.STRESS_DOORS``): it is for
evaluation only, never generated, trained, distilled or selected on (``generate`` refuses it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from safediff_core.errors import ConfigError
from safediff_core.sim.doors import (
    PROXY_SEEN_DOOR_IDS,
    PROXY_UNSEEN_DOOR_IDS,
    SEEN_DOOR_IDS,
    STRESS_DOOR_IDS,
    UNSEEN_DOOR_IDS,
)
from safediff_core.task.profiles import Profile

if TYPE_CHECKING:  # the simulator loads only when an environment is built, so the table stays light
    from safediff_core.sim.domains import Domain
    from safediff_core.sim.env import DisturbanceConfig, EnvConfig

Role = Literal["train", "val", "test", "extra", "stress"]


@dataclass(frozen=True)
class Split:
    """One scenario split."""

    name: str
    doors: tuple[int, ...]
    """Door ids its scenarios draw from."""
    domain: str
    """The world it runs in: a name of :data:`safediff_core.sim.domains.DOMAINS` (``sim``, the main
    simulator, or ``real_proxy``)."""
    role: Role
    """``train``: demonstrations to train on; ``val``: closed-loop scenarios that pick a training's
    checkpoint (never a test scenario); ``test``: evaluation; ``extra``: data that may join a training
    split's windows (``train --add``); ``stress``: evaluation only, of doors outside the catalogue's
    ranges (no demonstration is ever generated from it)."""
    draw_doors: bool
    """``True``: each scenario draws its door uniformly from its seed (the paper's "door type uniform over
    assets"); ``False``: scenarios cycle through the doors in order (balanced test coverage)."""
    size_field: str | None
    """The :class:`~safediff_core.task.profiles.Profile` field with the split's number of scenarios
    (``None``: only as many as asked for, e.g. the validation rollouts)."""
    validation: str | None = None
    """Training splits: the split whose scenarios the closed-loop checkpoint selection rolls out."""
    summary: str = ""

    def size(self, profile: Profile) -> int:
        """Number of scenarios at ``profile``."""
        if self.size_field is None:
            raise ConfigError(f"split {self.name!r} has no profile size: give the number of episodes")
        return int(getattr(profile, self.size_field))

    @property
    def domain_config(self) -> Domain:
        """The :class:`~safediff_core.sim.domains.Domain` it runs in."""
        from safediff_core.sim.domains import DOMAINS

        return DOMAINS[self.domain]

    def env_config(
        self, *, render: bool = True, image_size: int | None = None, disturbance: DisturbanceConfig | None = None
    ) -> EnvConfig:
        """The environment that runs this split's scenarios: its domain, its doors."""
        return self.domain_config.env_config(self.doors, render=render, image_size=image_size, disturbance=disturbance)


SPLITS: dict[str, Split] = {
    s.name: s
    for s in (
        Split("train", SEEN_DOOR_IDS, "sim", "train", True, "train_episodes", "val", "demonstrations"),
        Split("test_seen", SEEN_DOOR_IDS, "sim", "test", False, "test_seen_episodes", summary="seen doors"),
        Split("test_unseen", UNSEEN_DOOR_IDS, "sim", "test", False, "test_unseen_episodes", summary="unseen doors"),
        Split("val", SEEN_DOOR_IDS, "sim", "val", True, None, summary="checkpoint selection rollouts"),
        Split(
            "onpolicy",
            SEEN_DOOR_IDS,
            "sim",
            "extra",
            True,
            "onpolicy_episodes",
            summary="a trained model's closed-loop episodes, labelled by the oracle (DAgger)",
        ),
        Split(
            "proxy_train",
            PROXY_SEEN_DOOR_IDS,
            "real_proxy",
            "train",
            True,
            "proxy_demos",
            "proxy_val",
            "real-proxy demonstrations",
        ),
        Split("proxy_val", PROXY_SEEN_DOOR_IDS, "real_proxy", "val", True, None, summary="real-proxy validation"),
        Split(
            "proxy_seen", PROXY_SEEN_DOOR_IDS, "real_proxy", "test", False, "proxy_trials", summary="real-proxy trials"
        ),
        Split(
            "proxy_unseen",
            PROXY_UNSEEN_DOOR_IDS,
            "real_proxy",
            "test",
            False,
            "proxy_trials",
            summary="real-proxy trials on its unseen doors",
        ),
        Split(
            "stress",
            STRESS_DOOR_IDS,
            "sim",
            "stress",
            False,
            None,
            summary="doors outside the catalogue (evaluation only)",
        ),
    )
}
"""Every split by name (the order is the command line's)."""


TEST_SPLITS = ("test_seen", "test_unseen")
"""The two test splits every benchmark table reports: doors seen in training and doors never seen."""


def get_split(name: str) -> Split:
    """Split lookup with an error that lists the valid names."""
    if name not in SPLITS:
        raise ConfigError(f"unknown split {name!r}: choose one of {', '.join(SPLITS)}")
    return SPLITS[name]


def splits_with_role(role: Role) -> tuple[str, ...]:
    """Names of the splits of one role, in table order."""
    return tuple(name for name, split in SPLITS.items() if split.role == role)


def sized_splits() -> tuple[str, ...]:
    """Splits a profile gives a size (those ``generate`` makes without ``--episodes``)."""
    return tuple(name for name, split in SPLITS.items() if split.size_field is not None)

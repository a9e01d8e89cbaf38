"""Named scales of every experiment, so that each notebook and command takes one ``--profile``.

``smoke`` is what CI runs (minutes on 2 cores), ``quick`` is the default of ``make reproduce``,
``full`` a long CPU run, ``paper`` the paper's sizes. Later stages (dataset, training) read their
sizes from the same profile.
"""

from __future__ import annotations

from dataclasses import dataclass

from safediff_core.doors import SEEN_DOOR_IDS, UNSEEN_DOOR_IDS


@dataclass(frozen=True)
class Profile:
    """Sizes of one scale of the project."""

    name: str
    eval_episodes: int
    """Scenarios per test split for benchmark evaluation."""
    train_episodes: int
    """Training demonstrations (seen doors)."""
    test_seen_episodes: int
    """Size of the ``test_seen`` scenario set."""
    test_unseen_episodes: int
    """Size of the ``test_unseen`` scenario set."""
    workers: int
    """Default worker processes."""
    train_epochs: int
    """Training epochs of the learned planners (the paper: 500). At ``quick`` one epoch is ~380
    steps of batch 64, ~2 minutes on 2 cores with its rollouts."""


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        "smoke",
        eval_episodes=4,
        train_episodes=24,
        test_seen_episodes=8,
        test_unseen_episodes=8,
        workers=1,
        train_epochs=2,
    ),
    "quick": Profile(
        "quick",
        eval_episodes=40,
        train_episodes=1000,
        test_seen_episodes=150,
        test_unseen_episodes=150,
        workers=2,
        train_epochs=6,
    ),
    "full": Profile(
        "full",
        eval_episodes=150,
        train_episodes=4000,
        test_seen_episodes=500,
        test_unseen_episodes=500,
        workers=2,
        train_epochs=30,
    ),
    "paper": Profile(
        "paper",
        eval_episodes=4580,
        train_episodes=47727,
        test_seen_episodes=4580,
        test_unseen_episodes=4438,
        workers=2,
        train_epochs=500,
    ),
}
DEFAULT_PROFILE = "quick"

SPLIT_DOORS: dict[str, tuple[int, ...]] = {
    "train": SEEN_DOOR_IDS,
    "test_seen": SEEN_DOOR_IDS,
    "test_unseen": UNSEEN_DOOR_IDS,
    "val": SEEN_DOOR_IDS,
}
"""Which catalogue doors each scenario split draws from. ``val`` holds the closed-loop scenarios that
training rolls out to pick its checkpoint: seen doors, seeds of their own, never a test scenario."""


def get_profile(name: str) -> Profile:
    """Profile lookup with an error that lists the valid names."""
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}: choose one of {', '.join(PROFILES)}")
    return PROFILES[name]


def split_size(profile: Profile, split: str) -> int:
    """Number of scenarios in ``split`` at ``profile``."""
    sizes = {
        "train": profile.train_episodes,
        "test_seen": profile.test_seen_episodes,
        "test_unseen": profile.test_unseen_episodes,
    }
    if split not in sizes:
        raise ValueError(f"unknown split {split!r}: choose one of {', '.join(sizes)}")
    return sizes[split]

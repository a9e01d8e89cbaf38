"""Named scales of every experiment, so that each notebook and command takes one ``--profile``.

``smoke`` is what CI runs (minutes on 2 cores), ``quick`` is the default of ``make reproduce``,
``full`` ``quick``'s data and training scored on more scenarios from three training seeds of
every learned method (``benchmarks/seed_table.py``, under 2 hours on 2 cores), ``paper`` the
paper's sizes. Later stages (dataset, training) read their
sizes from the same profile; which field sizes which split is the split table's
(:mod:`safediff_core.task.splits`).
"""

from __future__ import annotations

from dataclasses import dataclass

from safediff_core.errors import ConfigError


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
    """Training epochs of the learned planners (the paper: 500). ``quick`` and ``full`` train 2:
    with clean-plan prediction SafeDiff V+T scored the same after 1 and 3 epochs, and the second is
    the margin for the baselines (``benchmarks/results/seed_study.md``, ``recipe_study.md``; the
    training time is in ``docs/performance.md``). ``full`` spends its time on scenarios
    and training seeds instead."""
    proxy_demos: int = 110
    """Real-proxy demonstrations on the proxy's seen door (the paper: 110 real ones)."""
    proxy_trials: int = 10
    """Trials per cell of the Table 2 analogue (the paper: 10)."""
    proxy_epochs: int = 10
    """Epochs of the real-proxy trainings: 110 demonstrations are a tenth of ``quick``'s data, so an
    epoch is a tenth as long. ``quick`` trains 10: in the five 15-epoch runs the rollout cost at epoch
    10 was within 0.07 of epoch 15's, as the 30-epoch runs before them had levelled off by epoch 15
    ("Real-proxy epochs" in ``benchmarks/results/design_decisions.md``)."""
    onpolicy_episodes: int = 300
    """Closed-loop episodes of a trained model relabelled by the oracle (the ``onpolicy`` split,
    DAgger's aggregated data; see :mod:`safediff_core.data.demonstrator`)."""
    dagger_epochs: int = 1
    """Epochs of a DAgger round, which continues the model that collected the round's episodes on
    the demonstrations plus every on-policy split so far (:mod:`safediff_core.studies.dagger`)."""
    ablation_trials: int = 20
    """Trials per condition of the real-proxy per-shift ablation (notebook 06): twice Table 2's 10,
    the same trials in every condition."""
    train_seeds: tuple[int, ...] = (0,)
    """Training seeds of every learned method in the seed table (``benchmarks/seed_table.py``): one
    training run is one draw, so ``full`` scores three."""
    eval_batch: int = 20
    """Environments each evaluation worker runs in lockstep, their plans one model batch (the
    notebooks' evaluations of learned methods; the non-learned planners run one at a time). A
    batch of plans costs far less than the same plans one by one (``benchmarks/results/bench.md``),
    and planning is most of a learned method's evaluation."""


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        "smoke",
        eval_episodes=4,
        train_episodes=24,
        test_seen_episodes=8,
        test_unseen_episodes=8,
        workers=1,
        train_epochs=2,
        eval_batch=4,
        proxy_demos=8,
        proxy_trials=2,
        proxy_epochs=2,
        onpolicy_episodes=4,
        ablation_trials=2,
    ),
    "quick": Profile(
        "quick",
        eval_episodes=40,
        train_episodes=1000,
        test_seen_episodes=150,
        test_unseen_episodes=150,
        workers=2,
        train_epochs=2,
        proxy_demos=110,
        proxy_trials=10,
    ),
    "full": Profile(
        "full",
        eval_episodes=150,
        train_episodes=1000,
        test_seen_episodes=500,
        test_unseen_episodes=500,
        workers=2,
        train_epochs=2,
        proxy_demos=110,
        proxy_trials=50,
        proxy_epochs=60,
        onpolicy_episodes=1200,
        ablation_trials=100,
        train_seeds=(0, 1, 2),
    ),
    "paper": Profile(
        "paper",
        eval_episodes=4580,
        train_episodes=47727,
        test_seen_episodes=4580,
        test_unseen_episodes=4438,
        workers=2,
        train_epochs=500,
        proxy_demos=110,
        proxy_trials=10,
        proxy_epochs=500,
    ),
}


def get_profile(name: str) -> Profile:
    """Profile lookup with an error that lists the valid names."""
    if name not in PROFILES:
        raise ConfigError(f"unknown profile {name!r}: choose one of {', '.join(PROFILES)}")
    return PROFILES[name]

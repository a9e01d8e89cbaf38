"""On-policy data for the learned planners (DAgger, Ross, Gordon and Bagnell 2011).

Behaviour cloning trains on the demonstrator's states. In closed loop a model's small errors move it
to states the demonstrations never visited, where its errors are larger (compounding error). Our
training logs showed the symptom: SafeDiff's validation loss kept falling while its closed-loop
harmful force on the validation rollouts rose. DAgger's remedy needs an expert that can label any
state, and ours can: the oracle's plan is a function of the observation and the true arc
(:mod:`safediff_core.data.demonstrator`). One round:

1. roll the trained model out on seen doors (the ``onpolicy`` split: its own scenarios, never a test
   scenario), executing its plans and recording the oracle's label at every tick;
2. continue training the model that drove those episodes on the demonstrations plus every round's
   relabelled episodes, for ``Profile.dagger_epochs`` (1 at ``quick``): the learner of round ``r``
   starts where round ``r - 1`` ended, as the data of round ``r`` starts from the data before it.

Round ``r`` executes the model of round ``r - 1`` and adds its episodes to every earlier round's.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from safediff_core.data.generate import GenerateConfig, fingerprinted_config, generate
from safediff_core.data.index import load_index
from safediff_core.data.storage import read_shard
from safediff_core.studies.table1 import compare_methods
from safediff_core.task.regime import CALM, Regime
from safediff_core.training import TrainingData, train_for_profile

DAGGER = "+dagger"
"""Suffix of a method's name in result tables for its DAgger-trained model (``safediff+dagger``)."""

ROUND_SEED_STRIDE = 1000
"""Round ``r`` draws the ``onpolicy`` scenarios of base seed ``seed + r * ROUND_SEED_STRIDE``, so
each round meets new scenarios."""


def onpolicy_config(
    artifacts_dir: Path,
    profile: str,
    executor_run: Path,
    seed: int = 0,
    round_index: int = 0,
    regime: Regime = CALM,
    demonstrator: str = "oracle",
) -> GenerateConfig:
    """The generation of one round's on-policy episodes, in a folder named by its fingerprint (which
    covers the executing model's weights: another model's episodes are another dataset). ``regime``: the
    closed loop's conditions (the planned states the model runs per plan; under a periodic push the
    oracle's labels compensate it once begun, ``policies.privileged.push_compensated``); ``demonstrator``:
    who relabels (``policies.demonstrators.DEMONSTRATORS``), the one the demonstrations were labelled by."""
    fields = {"split": "onpolicy", "seed": seed + round_index * ROUND_SEED_STRIDE, "executor": Path(executor_run)}
    fields |= {"regime": regime, "demonstrator": demonstrator}
    return fingerprinted_config(artifacts_dir, profile, "dataset-onpolicy", **fields)


def dagger(
    dataset_dir: Path,
    artifacts_dir: Path,
    profile: str,
    method: str,
    start_run: Path,
    rounds: int = 1,
    seed: int = 0,
    progress: bool = True,
    regime: Regime = CALM,
    demonstrator: str = "oracle",
) -> list[dict]:
    """``rounds`` DAgger rounds from ``start_run`` (a behaviour-cloned run of ``method`` on
    ``dataset_dir``'s ``train`` split). Returns one record per round: the executing run, the
    on-policy split folder it produced, and the run trained on the aggregate. Every step is reused
    when its folder is complete, so a notebook re-run costs nothing. ``regime``: the conditions of the
    closed loop (planned states per plan, a periodic push whose labels compensate it), for the relabelled
    episodes and the checkpoint selection alike; ``demonstrator``: who relabels those episodes (the
    demonstrations' own labeller)."""
    records, added, executor = [], (), Path(start_run)
    for r in range(rounds):
        config = onpolicy_config(artifacts_dir, profile, executor, seed, r, regime, demonstrator)
        generate(config, progress=progress)
        added = (*added, config.split_dir)
        data = TrainingData(Path(dataset_dir), init_from=executor, add=added)
        run = train_for_profile(
            data,
            artifacts_dir,
            profile,
            method,
            seed=seed,
            progress=progress,
            rollout_regime=regime,
        )
        records.append({"round": r + 1, "executor": executor, "onpolicy": config.split_dir, "run": run})
        executor = run
    return records


def target_deviations(split_dir: Path, max_episodes: int | None = None) -> np.ndarray:
    """Distance (m) between the executed target and the oracle's safe target at every recorded tick.

    For demonstrations it is the designed perturbation; for on-policy episodes, how far the model's
    own plan was from the safe one: the distribution shift behaviour cloning never trains on.
    """
    split_dir = Path(split_dir)
    index = load_index(split_dir.parent, split_dir.name)
    wanted = set(index["index"].head(max_episodes or len(index)).tolist())
    out = []
    for shard_id in sorted(index["shard"].unique()):
        shard = read_shard(split_dir / f"shard_{shard_id:05d}.zarr", arrays=("offsets",))
        starts = np.concatenate([[0], shard["episode_ends"][:-1]])
        for record, start, end in zip(shard["episodes"], starts, shard["episode_ends"], strict=True):
            if record["index"] in wanted:
                out.append(np.linalg.norm(shard["offsets"][start:end], axis=1))
    return np.concatenate(out) if out else np.zeros(0)


def dagger_claims(
    long: pd.DataFrame, traces: Mapping[tuple[str, str], pd.DataFrame], methods: tuple[str, ...]
) -> pd.DataFrame:
    """What DAgger changes, checked on a long table and the traces behind it (both splits; "clearly"
    from the paired interval, ``studies.table1.compare_methods``): each method with DAgger against itself
    without, and SafeDiff V+T against every other method with DAgger on both (the paper's claims, on
    equal data)."""
    rows = []
    for split in sorted(long["split"].unique()):
        for method in methods:
            for metric, lower in (("AHF", True), ("SuR", False)):
                rows.append(compare_methods(long, traces, method + DAGGER, method, split, metric, lower))
        if "safediff" in methods:
            for other in (m for m in methods if m != "safediff"):
                for metric, lower in (("AHF", True), ("SuR", False)):
                    rows.append(
                        compare_methods(long, traces, "safediff" + DAGGER, other + DAGGER, split, metric, lower)
                    )
    return pd.DataFrame(rows)

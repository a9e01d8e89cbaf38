"""Run folders of the notebooks and ``make reproduce``: where a run's folder is (named by a fingerprint
of everything that shapes the result) and training it once per profile. The notebooks' choice between a
shipped model and a run trained here is :mod:`safediff_core.shipping`'s."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from safediff_core.data.index import read_generation
from safediff_core.models.checkpoint import resolve_checkpoint_dir
from safediff_core.paths import runs_dir
from safediff_core.task.profiles import get_profile
from safediff_core.task.splits import get_split
from safediff_core.training.loop import TrainingData, train_planner
from safediff_core.training.recipes import (
    REGIME_FIELDS,
    diffusion_config_for_profile,
    model_config_for_profile,
    train_config_for_profile,
)


def run_is_complete(
    run_dir: Path, profile: str, proxy: bool = False, seed: int = 0, dagger: bool = False, epochs: int | None = None
) -> bool:
    """The run has its selected checkpoint and has trained every epoch of the profile's recipe (or
    ``epochs``, where its recipe was given more)."""
    epochs = epochs or train_config_for_profile(profile, proxy=proxy, dagger=dagger, seed=seed).epochs
    return (Path(run_dir) / "best").exists() and len(read_train_log(run_dir)) >= epochs


def run_dir_for(
    artifacts_dir: Path,
    profile: str,
    method: str,
    data: TrainingData | Path,
    seed: int = 0,
    rollout_execute: int = 1,
    **recipe_overrides,
) -> Path:
    """Where the notebooks keep a profile's run of ``method``: ``artifacts/<profile>/runs/<method>-<fingerprint>``.

    The fingerprint covers the dataset folder, split, fraction and initial checkpoint, the model and
    the training recipe, so notebooks 02 and 03 (and the benchmark) share one run, and a changed
    recipe never resumes an old one. A split that holds fewer episodes than the profile's (the
    preview a fast-path DAgger round trains on) adds its count, so its run is never taken for one
    trained on the whole split. ``rollout_execute``: the planned states per plan its checkpoint is
    selected in (``TrainConfig.rollout_execute``); ``recipe_overrides``: other fields of the recipe
    (``epochs``, ``rollout_disturbance``).
    """
    data = data if isinstance(data, TrainingData) else TrainingData(Path(data))
    config = train_config_for_profile(
        profile, proxy=data.proxy, dagger=data.dagger, seed=seed, rollout_execute=rollout_execute, **recipe_overrides
    )
    model_config = model_config_for_profile(profile, method)
    init = resolve_checkpoint_dir(Path(data.init_from)).parent.name if data.init_from is not None else None
    recipe = dataclasses.asdict(config)
    for name, default in REGIME_FIELDS.items():  # at their defaults, runs keep their earlier folder names
        if recipe[name] == default:
            del recipe[name]
    key = [method, Path(data.dataset_dir).name, dataclasses.asdict(model_config), recipe]
    diffusion = diffusion_config_for_profile(profile, method)
    if diffusion is not None:  # only where it is not the default, so the other profiles' folders keep their names
        key.append(dataclasses.asdict(diffusion))
    if data != TrainingData(data.dataset_dir):
        key += [data.split, data.fraction, init]
    if data.add:
        key += [f"{Path(f).parent.name}/{Path(f).name}" for f in data.add]
    held, split = read_generation(Path(data.dataset_dir) / data.split).get("episodes"), get_split(data.split)
    if held is not None and split.size_field is not None and held < split.size(get_profile(profile)):
        key.append({"episodes": held})
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:8]
    return runs_dir(artifacts_dir, profile) / f"{method}-{digest}"


def train_for_profile(
    data: TrainingData | Path,
    artifacts_dir: Path,
    profile: str,
    method: str,
    seed: int = 0,
    progress: bool = True,
    rollout_execute: int = 1,
    **recipe_overrides,
) -> Path:
    """Train ``method`` with the profile's recipe unless its run is complete; returns the run folder.
    ``rollout_execute``: select its checkpoint on rollouts that execute that many planned states per
    plan; ``recipe_overrides``: other recipe fields (``epochs``, ``rollout_disturbance``)."""
    data = data if isinstance(data, TrainingData) else TrainingData(Path(data))
    run_dir = run_dir_for(artifacts_dir, profile, method, data, seed, rollout_execute, **recipe_overrides)
    config = train_config_for_profile(
        profile, proxy=data.proxy, dagger=data.dagger, seed=seed, rollout_execute=rollout_execute, **recipe_overrides
    )
    if run_is_complete(run_dir, profile, data.proxy, seed, data.dagger, config.epochs):
        return run_dir
    model_config = model_config_for_profile(profile, method)
    diffusion = diffusion_config_for_profile(profile, method)
    train_planner(data, run_dir, method, model_config, config, diffusion, progress=progress)
    return run_dir


def read_train_log(run_dir: Path):
    """``train_log.csv`` of a run as a DataFrame (empty when the run has not finished an epoch)."""
    import pandas as pd

    path = Path(run_dir) / "train_log.csv"
    return pd.read_csv(path) if path.exists() else pd.DataFrame()

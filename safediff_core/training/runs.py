"""Run folders of the notebooks and ``make reproduce``: where a run's folder is (named by a fingerprint
of everything that shapes the result) and training it once per profile. The notebooks' choice between a
shipped model and a run trained here is :mod:`safediff_core.shipping`'s."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from safediff_core.data.index import read_generation
from safediff_core.errors import ConfigError
from safediff_core.models.checkpoint import resolve_checkpoint_dir
from safediff_core.paths import project_root, runs_dir
from safediff_core.task.profiles import get_profile
from safediff_core.task.splits import get_split
from safediff_core.training.loop import TrainingData, train_planner
from safediff_core.training.recipes import (
    TrainConfig,
    diffusion_config_for_profile,
    distils,
    model_config_for_profile,
    student_configs,
    teacher_recipe,
    train_config_for_profile,
)
from safediff_core.utils.fingerprint import fingerprint_dict, versioned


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
    **recipe_overrides,
) -> Path:
    """Where the notebooks keep the run of ``method``'s planner: ``artifacts/<profile>/runs/<method>-<fingerprint>``.

    The fingerprint covers the dataset folder, split, fraction and initial checkpoint, the model and
    the training recipe, so notebooks 02 and 03 (and the benchmark) share one run, and a changed
    recipe never resumes an old one. A split that holds fewer episodes than the profile's (the
    preview a fast-path DAgger round trains on) adds its count, so its run is never taken for one
    trained on the whole split. ``recipe_overrides``: fields of the recipe (``epochs``, the regime its
    checkpoint is selected in, ``rollout_regime``). Where the profile distils (``recipes.distils``) the planner
    is the student, whose fingerprint names its teacher's run (:func:`teacher_run_dir_for`).
    """
    data = data if isinstance(data, TrainingData) else TrainingData(Path(data))
    teacher = teacher_run_dir_for(artifacts_dir, profile, method, data, seed, **recipe_overrides)
    if not distils(profile, method):
        return teacher
    config = _recipe(profile, data, seed, recipe_overrides)
    network, sampler = student_configs(profile, method)
    init = _student_init(data)
    # The student's sampler whole (a student's name has always digested every field of it).
    key = [method, teacher.name, dataclasses.asdict(network), dataclasses.asdict(sampler), _recipe_key(config)]
    if init is not None:
        key.append(resolve_checkpoint_dir(init).parent.name)
    return runs_dir(artifacts_dir, profile) / f"{method}-{_digest(key)}"


def teacher_run_dir_for(
    artifacts_dir: Path,
    profile: str,
    method: str,
    data: TrainingData | Path,
    seed: int = 0,
    **recipe_overrides,
) -> Path:
    """The run of the network ``method`` trains on ``data`` (the teacher, where the profile distils;
    the planner itself elsewhere): :func:`run_dir_for`'s fingerprint of the teacher's data, model
    and recipe (:func:`~safediff_core.training.recipes.teacher_recipe`)."""
    data = _teacher_data(data if isinstance(data, TrainingData) else TrainingData(Path(data)), profile, method)
    config = teacher_recipe(profile, method, _recipe(profile, data, seed, recipe_overrides))
    model_config = model_config_for_profile(profile, method)
    init = resolve_checkpoint_dir(Path(data.init_from)).parent.name if data.init_from is not None else None
    key = [method, Path(data.dataset_dir).name, dataclasses.asdict(model_config), _recipe_key(config)]
    diffusion = diffusion_config_for_profile(profile, method)
    if diffusion is not None:  # only where it is not the default, so the other profiles' folders keep their names
        key.append(fingerprint_dict(diffusion))  # the DDIM runs keep the names they had before samplers
    if data != TrainingData(data.dataset_dir):
        key += [data.split, data.fraction, init]
    if data.add:
        key += [f"{Path(f).parent.name}/{Path(f).name}" for f in data.add]
    held, split = read_generation(Path(data.dataset_dir) / data.split).get("episodes"), get_split(data.split)
    if held is not None and split.size_field is not None and held < split.size(get_profile(profile)):
        key.append({"episodes": held})
    return runs_dir(artifacts_dir, profile) / f"{method}-{_digest(key)}"


def _recipe(profile: str, data: TrainingData, seed: int, overrides: dict) -> TrainConfig:
    return train_config_for_profile(profile, proxy=data.proxy, dagger=data.dagger, seed=seed, **overrides)


def _recipe_key(config: TrainConfig) -> dict:
    return config.fingerprint_record()


def _digest(key: list) -> str:
    return hashlib.sha256(json.dumps(versioned(key), sort_keys=True).encode()).hexdigest()[:8]


def teacher_checkpoint(student: Path) -> Path | None:
    """The teacher a distilled checkpoint (or run) learned from, as its ``config.json`` names it
    (relative to the project root); ``None`` for a model that is no student, or a run not trained yet
    (whose fingerprint a caller may ask for before training it)."""
    checkpoint = resolve_checkpoint_dir(Path(student))
    if not (checkpoint / "config.json").exists():
        return None
    named = json.loads((checkpoint / "config.json").read_text()).get("teacher")
    if named is None:
        return None
    teacher = Path(named) if Path(named).is_absolute() else project_root() / named
    if not (teacher / "config.json").exists():
        raise ConfigError(f"{checkpoint} was distilled from {named}, which is not there: restore it or train anew")
    return teacher


def _teacher_data(data: TrainingData, profile: str, method: str) -> TrainingData:
    """What the teacher trains on: ``data``, fine-tuned from the teacher of its initial checkpoint where
    that is a distilled student (a DDIM checkpoint is fine-tuned itself)."""
    if not distils(profile, method) or data.init_from is None:
        return data
    return dataclasses.replace(data, init_from=teacher_checkpoint(data.init_from) or data.init_from)


def _student_init(data: TrainingData) -> Path | None:
    """The student fine-tuning starts from: the initial checkpoint where it is a distilled student."""
    if data.init_from is None or teacher_checkpoint(data.init_from) is None:
        return None
    return data.init_from


def train_for_profile(
    data: TrainingData | Path,
    artifacts_dir: Path,
    profile: str,
    method: str,
    seed: int = 0,
    progress: bool = True,
    **recipe_overrides,
) -> Path:
    """Train ``method``'s planner with the profile's recipe unless its run is complete; returns the run
    folder. Where the profile distils, first its teacher (fine-tuned from the initial student's
    teacher when ``data`` fine-tunes), then the student from it (fine-tuned from the initial student).
    ``recipe_overrides``: recipe fields (``epochs``; ``rollout_regime``, the conditions the checkpoints
    are selected in)."""
    data = data if isinstance(data, TrainingData) else TrainingData(Path(data))
    config = _recipe(profile, data, seed, recipe_overrides)
    teacher_data = _teacher_data(data, profile, method)
    teacher = teacher_run_dir_for(artifacts_dir, profile, method, data, seed, **recipe_overrides)
    if not run_is_complete(teacher, profile, data.proxy, seed, data.dagger, config.epochs):
        model_config = model_config_for_profile(profile, method)
        diffusion = diffusion_config_for_profile(profile, method)
        recipe = teacher_recipe(profile, method, config)
        train_planner(teacher_data, teacher, method, model_config, recipe, diffusion, progress=progress)
    if not distils(profile, method):
        return teacher
    student = run_dir_for(artifacts_dir, profile, method, data, seed, **recipe_overrides)
    if not run_is_complete(student, profile, data.proxy, seed, data.dagger, config.epochs):
        student_data = dataclasses.replace(data, init_from=_student_init(data), teacher=teacher / "best")
        network, sampler = student_configs(profile, method)
        train_planner(student_data, student, method, network, config, sampler, progress=progress)
    return student


def read_train_log(run_dir: Path):
    """``train_log.csv`` of a run as a DataFrame (empty when the run has not finished an epoch)."""
    import pandas as pd

    path = Path(run_dir) / "train_log.csv"
    return pd.read_csv(path) if path.exists() else pd.DataFrame()

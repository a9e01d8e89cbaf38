"""Training of every learned method: the loop (:mod:`.loop`), the recipes per profile
(:mod:`.recipes`) and the run folders (:mod:`.runs`). Shipped models are :mod:`safediff_core.shipping`'s."""

from safediff_core.training.loop import TRAIN_STATE_FILE, TrainingData, TrainReport, assemble_batch, train_planner
from safediff_core.training.recipes import (
    TrainConfig,
    diffusion_config_for_profile,
    model_config_for_profile,
    student_configs,
    train_config_for_profile,
)
from safediff_core.training.runs import read_train_log, run_dir_for, train_for_profile

__all__ = [
    "TRAIN_STATE_FILE",
    "TrainConfig",
    "TrainingData",
    "assemble_batch",
    "diffusion_config_for_profile",
    "model_config_for_profile",
    "read_train_log",
    "run_dir_for",
    "student_configs",
    "train_config_for_profile",
    "train_for_profile",
    "TrainReport",
    "train_planner",
]

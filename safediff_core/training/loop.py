"""Training of every learned planner (SafeDiff V+T and V, and the baselines) on dataset windows.

All methods share this loop, the recipe of their profile, the EMA, the rollout-based checkpoint
selection and the resumable state; only ``model.compute_loss`` differs (denoising MSE for the
diffusion methods, MSE for See-Hear-Feel, L1 + KL for Haptic-ACT). A distillation
(``TrainingData.teacher``) adds its teacher's plans to the windows once, before the first epoch.

The optimisation recipes are :mod:`safediff_core.training.recipes`'s; run folders and the
profile-level entry point :mod:`safediff_core.training.runs`'s.

The EMA (0.995) uses the usual warm-up ``min(0.995, (1 + n) / (10 + n))`` (``diffusers.EMAModel``): a
plain 0.995 average would still hold 20% of the random initial weights after 300 steps.

Every epoch logs the training loss, the EMA model's validation loss and a closed-loop **rollout
score** on the ``val`` scenarios (seen doors, seeds of their own) to ``train_log.csv``, and writes
``last/``; ``best/`` keeps the epoch with the lowest **rollout cost**
(:func:`~safediff_core.task.metrics.selection_cost`), as Diffusion Policy recommends (the denoising
loss barely tracks task success):

    cost = AHF + F_max * (fraction of validation doors left below the success angle),

the validation rollouts' mean harmful force, with a door that did not open charged the success
rule's force limit. It weighs force and success on one continuous scale: the earlier rule (highest
SuR, then lowest AHF) let one lucky success outweigh a halved force ("Checkpoint selection" in
``benchmarks/results/design_decisions.md``). The full training state
is saved after each epoch, so an interrupted run resumes where it stopped. Device: CUDA when
present, else CPU.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import torch
from tqdm.auto import tqdm

from safediff_core.data.index import content_digest, load_index
from safediff_core.data.storage import DatasetError
from safediff_core.data.windows import WindowDataset, split_episodes
from safediff_core.errors import ConfigError
from safediff_core.models.checkpoint import resolve_checkpoint_dir, save_checkpoint
from safediff_core.models.common import PlanIOConfig
from safediff_core.models.diffusion import DiffusionConfig
from safediff_core.models.normalizer import Normalizer
from safediff_core.models.registry import build_model, default_config
from safediff_core.paths import relative_to_root
from safediff_core.task.metrics import MetricsConfig
from safediff_core.task.regime import Regime
from safediff_core.task.splits import get_split
from safediff_core.training.recipes import TrainConfig
from safediff_core.utils.atomic import atomic_path
from safediff_core.utils.locks import folder_lock
from safediff_core.utils.threads import torch_threads

TRAIN_STATE_FILE = "training_state.pt"
ROLLOUT_BATCH = 20
"""Environments the validation rollouts run in lockstep (their plans are one model batch)."""


def _device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def assemble_batch(
    tensors: dict[str, torch.Tensor], index: torch.Tensor, device: torch.device
) -> dict[str, torch.Tensor]:
    """Rows ``index`` of the in-memory split, images as float (B, 3, H, W) in [0, 1] (also what
    :mod:`safediff_core.perf.train_profile` times)."""
    batch = {"image": tensors["image"][index].to(device).permute(0, 3, 1, 2).float().div_(255.0)}
    for key in ("state", "force_history", "label", *DISTILLATION_KEYS):
        if key in tensors:
            batch[key] = tensors[key][index].to(device)
    return batch


DISTILLATION_KEYS = ("noise", "teacher_plan")
"""The per-window tensors a distillation adds to its windows (:func:`add_teacher_plans`)."""


def add_teacher_plans(model, tensors: dict, seed: int, device: torch.device, batch_size: int = 256) -> None:
    """Draw one starting noise per window and store the teacher's plan from it beside the window.

    The teacher is frozen, so its plans are computed once, not at every epoch: the distillation then
    costs one teacher pass over the data plus the student's own epochs (with a fresh teacher pass per
    batch, most of a student's training was its teacher's passes).
    The noise comes from its own generator, so a resumed run recomputes the same targets."""
    n = len(tensors["state"])
    label = tensors["label"]
    noise = torch.randn(label.shape, generator=torch.Generator().manual_seed(seed), dtype=label.dtype)
    plans = []
    for start in tqdm(range(0, n, batch_size), desc="teacher plans", leave=False):
        index = torch.arange(start, min(start + batch_size, n))
        batch = assemble_batch(tensors, index, device)
        plans.append(model.teacher_plans(batch, noise[index].to(device)).cpu())
    tensors["noise"], tensors["teacher_plan"] = noise, torch.cat(plans)


@torch.no_grad()
def validation_loss(model: torch.nn.Module, tensors: dict, batch_size: int, device: torch.device) -> float:
    devices = [device] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(12345)  # the same noise draws every epoch, so the curve compares like with like
        total, n = 0.0, len(tensors["label"])
        for start in range(0, n, batch_size):
            index = torch.arange(start, min(start + batch_size, n))
            total += float(model.compute_loss(assemble_batch(tensors, index, device))) * len(index)
    return total / max(n, 1)


class RolloutScorer:
    """Closed-loop episodes of the current EMA model on validation scenarios (the same ones every epoch),
    run in lockstep on up to :data:`ROLLOUT_BATCH` environments and planned in one model batch, as
    ``evaluate --batch`` does."""

    def __init__(self, episodes: int, seed: int, split: str = "val", regime: Regime | None = None) -> None:
        from safediff_core.sim.env import DoorOpeningEnv
        from safediff_core.task.scenarios import scenario_set

        self.scenarios = scenario_set(split, episodes, seed)
        self.regime = regime or Regime()
        config = self.regime.env_config(split)
        self.envs = [DoorOpeningEnv(config) for _ in range(min(episodes, ROLLOUT_BATCH))]

    def score(self, model: torch.nn.Module, normalizer) -> dict[str, float]:
        import pandas as pd

        from safediff_core.policies.learned import LearnedPlanner, plan_batch
        from safediff_core.policies.rollout import run_episodes_lockstep
        from safediff_core.task.metrics import compute_metrics, selection_cost

        planner = LearnedPlanner.for_model(model, normalizer)
        planners = [planner] + [planner.replica() for _ in self.envs[1:]]
        results = run_episodes_lockstep(
            self.envs, planners, self.scenarios, plan_many=plan_batch, execute=self.regime.execute
        )
        traces = pd.concat([r.trace for r in results], ignore_index=True)
        metrics = compute_metrics(traces)
        return {
            "rollout_SuR": metrics["SuR"],
            "rollout_AHF": metrics["AHF"],
            "rollout_MHF": metrics["MHF"],
            "rollout_cost": selection_cost(traces),
        }

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _episode_subset(index, fraction: float):
    """The first ``fraction`` of a split's episodes by scenario index (at least two: one to validate)."""
    if not 0.0 < fraction <= 1.0:
        raise ConfigError(f"fraction must lie in (0, 1], got {fraction}")
    index = index.sort_values("index")
    return index.head(max(2, int(round(fraction * len(index)))))


class _Loaded(NamedTuple):
    """A trained model and the normaliser its weights were learned in."""

    model: torch.nn.Module
    normalizer: Normalizer


def _load_init(init_from: Path, method: str, model_config: PlanIOConfig) -> _Loaded:
    """The model and normaliser fine-tuning starts from; another method or architecture is refused."""
    from safediff_core.models.checkpoint import load_checkpoint

    model, normalizer, _ = load_checkpoint(init_from, method, model_config)
    return _Loaded(model, normalizer)


def _load_teacher(teacher: Path, method: str, diffusion_config: DiffusionConfig | None) -> _Loaded:
    """The DDIM model and normaliser a distilled student learns from; only a ``"distilled"`` run takes one."""
    from safediff_core.models.checkpoint import load_checkpoint

    if diffusion_config is None or diffusion_config.sampler != "distilled":
        raise ConfigError("a teacher is for distillation: train with DiffusionConfig(sampler='distilled')")
    model, normalizer, _ = load_checkpoint(teacher, method)
    return _Loaded(model, normalizer)


def _is_better(row: dict, best: dict | None, by_rollout: bool) -> bool:
    if best is None:
        return True
    if by_rollout:
        return row["rollout_cost"] < best["rollout_cost"]
    return row["val_loss"] < best["val_loss"] or math.isnan(best["val_loss"])


def _lr_factor(config: TrainConfig, step: int, total_steps: int, steps_per_epoch: int) -> float:
    warm = min(1.0, (step + 1) / config.warmup_steps) if config.warmup_steps else 1.0
    if config.lr_schedule == "cosine":
        return warm * 0.5 * (1.0 + math.cos(math.pi * min(step, total_steps) / max(total_steps, 1)))
    return warm * config.lr_decay ** (step // steps_per_epoch)


@dataclass(frozen=True)
class TrainingData:
    """What a run trains on: a split of a dataset folder, a leading fraction of it, the checkpoint
    it is fine-tuned from (``None``: from scratch) and split folders added whole (on-policy data)."""

    dataset_dir: Path
    split: str = "train"
    fraction: float = 1.0
    """Train on the first ``fraction`` of the split's episodes (by scenario index, so 20% of 110 is
    always the same 22)."""
    init_from: Path | None = None
    """**Fine-tuning**: a run directory or checkpoint folder whose weights and normaliser are the
    starting point (the normaliser is kept, since the weights were learned in its units); its method
    and architecture must be this run's."""
    add: tuple[Path, ...] = ()
    """Split folders (e.g. ``DATASET/onpolicy``) whose every episode joins the training windows (never
    the validation episodes), in the main split's normalised units: DAgger's aggregated data."""
    teacher: Path | None = None
    """**Distillation**: a trained DDIM checkpoint of the same method whose plans a ``"distilled"``
    student learns (``DiffusionConfig.sampler``); its normaliser is kept, since its plans are in its
    units. The student's architecture may differ from the teacher's."""

    @property
    def proxy(self) -> bool:
        """Real-proxy data get the real-proxy recipe (see :mod:`safediff_core.training.recipes`)."""
        return get_split(self.split).domain == "real_proxy"

    @property
    def dagger(self) -> bool:
        """A trained model continued on added on-policy data: a DAgger round, with its recipe."""
        return bool(self.add) and self.init_from is not None

    def record(self) -> dict:
        """What the run's settings and checkpoints say about the data (besides the dataset folder)."""
        init = str(resolve_checkpoint_dir(Path(self.init_from)).resolve()) if self.init_from is not None else None
        teacher = {"teacher": str(resolve_checkpoint_dir(Path(self.teacher)).resolve())} if self.teacher else {}
        return {
            "split": self.split,
            "fraction": self.fraction,
            "init_from": init,
            **({"add": [str(Path(f).resolve()) for f in self.add]} if self.add else {}),
            **teacher,
        }


def _relative_sources(record: dict) -> dict:
    """The initial checkpoint and added splits of a :meth:`TrainingData.record`, relative to the project
    root, as a checkpoint's ``config.json`` stores them."""
    out = {}
    if record.get("init_from") is not None:
        out["init_from"] = relative_to_root(record["init_from"])
    if "add" in record:
        out["add"] = [relative_to_root(f) for f in record["add"]]
    if "teacher" in record:
        out["teacher"] = relative_to_root(record["teacher"])
    return out


@dataclass
class _Windows:
    """The in-memory windows of one run."""

    train: dict[str, torch.Tensor]
    val: dict[str, torch.Tensor] | None
    normalizer: Normalizer
    train_episodes: int
    val_episodes: int
    data_digest: str
    """Of the split's whole episode index and its shards' array checksums, and every added folder's:
    what a resumed run must find again."""


def _load_windows(data: TrainingData, config: TrainConfig, init: _Loaded | None) -> _Windows:
    """Training windows (the split's training episodes plus every added folder) and validation windows,
    split by episode, normalised with the initial checkpoint's normaliser or one fitted here."""
    index = load_index(data.dataset_dir, data.split)
    digests = [content_digest(data.dataset_dir, data.split)]
    episodes = _episode_subset(index, data.fraction)
    train_ids, val_ids = split_episodes(episodes, config.val_fraction, config.seed)
    train_set = WindowDataset(data.dataset_dir, data.split, train_ids, normalizer=init.normalizer if init else None)
    normalizer = train_set.normalizer
    train = train_set.tensors()
    for folder in map(Path, data.add):
        digests.append(content_digest(folder.parent, folder.name))
        added = WindowDataset(folder.parent, folder.name, normalizer=normalizer).tensors()
        train = {k: torch.cat([train[k], added[k]]) for k in train}
    val = WindowDataset(data.dataset_dir, data.split, val_ids, normalizer=normalizer).tensors() if val_ids else None
    digest = hashlib.sha256(" ".join(digests).encode()).hexdigest()
    return _Windows(train, val, normalizer, len(train_ids), len(val_ids), digest)


def _train_epoch(
    model,
    ema,
    optimizer,
    tensors: dict,
    config: TrainConfig,
    epoch: int,
    schedule: tuple[int, int],
    generator: torch.Generator,
    device: torch.device,
) -> float:
    """One pass over the shuffled windows; returns the mean training loss."""
    steps_per_epoch, total_steps = schedule
    model.train()
    losses = []
    order = torch.randperm(len(tensors["state"]), generator=generator)
    for i in range(steps_per_epoch):
        step = epoch * steps_per_epoch + i
        for group in optimizer.param_groups:
            group["lr"] = config.lr * _lr_factor(config, step, total_steps, steps_per_epoch)
        index = order[i * config.batch_size : (i + 1) * config.batch_size]
        loss = model.compute_loss(assemble_batch(tensors, index, device))
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        ema.step(model.parameters())
        losses.append(loss.item())
    return sum(losses) / len(losses)


@dataclass(frozen=True)
class TrainReport:
    """What one training did (:func:`train_planner`); its fields also read by key (``report["best"]``)."""

    method: str
    epochs: int
    """Epochs of the recipe (a resumed run counts the ones it did before)."""
    windows: int
    """Training windows per epoch."""
    best: dict | None
    """The log row of the epoch ``best/`` holds (``None`` before an epoch was selectable)."""
    seconds: float
    """The training's own time, set-up included, summed over its resumptions."""
    log: list[dict]
    """Every epoch's log row (``train_log.csv``)."""

    def __getitem__(self, name: str):
        if name not in {f.name for f in dataclasses.fields(self)}:
            raise KeyError(name)
        return getattr(self, name)


def train_planner(
    data: TrainingData | Path,
    out_dir: Path,
    method: str = "safediff",
    model_config: PlanIOConfig | None = None,
    train_config: TrainConfig | None = None,
    diffusion_config: DiffusionConfig | None = None,
    progress: bool = True,
) -> TrainReport:
    """Train ``method`` on ``data`` (a :class:`TrainingData`, or a dataset folder whose ``train`` split is
    used whole); checkpoints go to ``out_dir``. The closed-loop rollouts that pick ``best/`` run in the
    training split's validation split (``proxy_val`` for ``proxy_train``).

    If ``out_dir`` holds the training state of an interrupted run with the same settings, training
    resumes after its last finished epoch; a run directory of other settings is refused, and so is one
    another live training holds (:func:`~safediff_core.utils.locks.folder_lock`).
    """
    train_config = train_config or TrainConfig()
    with folder_lock(Path(out_dir), f"train {method}"), torch_threads(train_config.threads):
        return _train(data, Path(out_dir), method, model_config, train_config, diffusion_config, progress)


@dataclass
class _Run:
    """One training's live objects, built in the order that fixes its random draws."""

    method: str
    train_config: TrainConfig
    out_dir: Path
    device: torch.device
    windows: _Windows
    model: torch.nn.Module
    ema_model: torch.nn.Module
    ema: object
    optimizer: torch.optim.Optimizer
    generator: torch.Generator
    steps_per_epoch: int
    settings: dict
    """What a resumed run must share with the stored one."""
    extra: dict
    """What every checkpoint's ``config.json`` records of its training (the dataset relative to the
    project root: a shipped config names no machine's folders)."""

    @property
    def schedule(self) -> tuple[int, int]:
        return self.steps_per_epoch, self.steps_per_epoch * self.train_config.epochs


def _set_up(
    data: TrainingData,
    out_dir: Path,
    method: str,
    model_config: PlanIOConfig | None,
    train_config: TrainConfig,
    diffusion_config: DiffusionConfig | None,
) -> _Run:
    """Seed, load the data and the initial weights, build the model, its EMA twin and the optimiser."""
    from diffusers.training_utils import EMAModel

    model_config = default_config(method, model_config)
    torch.manual_seed(train_config.seed)
    device = _device()
    init = _load_init(data.init_from, method, model_config) if data.init_from is not None else None
    teacher = _load_teacher(data.teacher, method, diffusion_config) if data.teacher is not None else None
    if init is not None and teacher is not None and init.normalizer != teacher.normalizer:
        raise ConfigError(
            f"{data.init_from} and its teacher {data.teacher} normalise differently: a student fine-tuned "
            "against a teacher must share its units (fine-tune the teacher from the student's own teacher)"
        )
    windows = _load_windows(data, train_config, init or teacher)
    label_horizon = windows.train["label"].shape[1]
    if label_horizon != model_config.horizon:
        raise DatasetError(
            f"{Path(data.dataset_dir) / data.split}: its labels hold {label_horizon} states, the "
            f"{method} model plans {model_config.horizon} (the recording's label_horizon must match the model's)"
        )
    model = build_model(method, model_config, diffusion_config).to(device)
    if init is not None:
        model.load_state_dict(init.model.state_dict())
    ema_model = build_model(method, model_config, diffusion_config).to(device)
    if teacher is not None:
        for student in (model, ema_model):
            student.attach_teacher(teacher.model.to(device))
        for offset, split in enumerate((windows.train, windows.val)):
            if split is not None:
                add_teacher_plans(model, split, train_config.seed + offset, device)
    ema = EMAModel(model.parameters(), decay=train_config.ema_decay, foreach=True)
    optimizer = torch.optim.AdamW(
        model.parameters(), lr=train_config.lr, weight_decay=train_config.weight_decay, fused=True
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    trained_on = data.record()
    train_record = train_config.record()
    settings = {
        "method": method,
        "model_config": dataclasses.asdict(model_config),
        "diffusion_config": dataclasses.asdict(model.diffusion_config) if model.stochastic else None,
        "train_config": train_record,
        "dataset": str(Path(data.dataset_dir).resolve()),
        **trained_on,
        "data_digest": windows.data_digest,
    }
    extra = {
        "train_config": train_record,
        "dataset": relative_to_root(data.dataset_dir),
        **trained_on,
        **_relative_sources(trained_on),
        "train_episodes": windows.train_episodes,
        "val_episodes": windows.val_episodes,
    }
    generator = torch.Generator().manual_seed(train_config.seed)
    steps_per_epoch = max(1, len(windows.train["state"]) // train_config.batch_size)
    return _Run(
        method, train_config, out_dir, device, windows, model, ema_model, ema, optimizer, generator,
        steps_per_epoch, settings, extra,
    )  # fmt: skip


def _train(
    data: TrainingData | Path,
    out_dir: Path,
    method: str,
    model_config: PlanIOConfig | None,
    train_config: TrainConfig,
    diffusion_config: DiffusionConfig | None,
    progress: bool,
) -> TrainReport:
    data = data if isinstance(data, TrainingData) else TrainingData(Path(data))
    set_up_start = time.perf_counter()  # a distillation's teacher plans are part of its time
    run = _set_up(data, out_dir, method, model_config, train_config, diffusion_config)
    state_path = out_dir / TRAIN_STATE_FILE
    log_rows, best = _resume(
        state_path, run.settings, out_dir, run.model, run.ema, run.optimizer, run.generator
    )  # fmt: skip
    scorer = None
    if train_config.rollout_episodes:
        scorer = RolloutScorer(
            train_config.rollout_episodes,
            train_config.seed,
            get_split(data.split).validation,
            train_config.rollout_regime,
        )
    first_epoch = len(log_rows)
    start = set_up_start - (log_rows[-1]["seconds"] if log_rows else 0.0)
    epochs = tqdm(
        range(first_epoch, train_config.epochs),
        desc=f"train {method}",
        disable=not progress,
        initial=first_epoch,
        total=train_config.epochs,
    )
    try:
        for epoch in epochs:
            row = _epoch(run, epoch, scorer)
            row["seconds"] = time.perf_counter() - start
            log_rows.append(row)
            epochs.set_postfix(
                {k: f"{row[k]:.3g}" for k in ("train_loss", "val_loss", "rollout_SuR", "rollout_AHF") if k in row}
            )
            best = _checkpoint(run, epoch, row, best, scorer)
            _write_log(out_dir / "train_log.csv", log_rows)
            _save_state(state_path, run.model, run.ema, run.optimizer, run.generator, run.settings, log_rows, best)
    finally:
        if scorer is not None:
            scorer.close()
    return TrainReport(
        method=method,
        epochs=train_config.epochs,
        windows=len(run.windows.train["state"]),
        best=best,
        seconds=log_rows[-1]["seconds"] if log_rows else 0.0,
        log=log_rows,
    )


def _epoch(run: _Run, epoch: int, scorer: RolloutScorer | None) -> dict:
    """One epoch of optimiser steps, then the EMA model's validation loss and, on rollout epochs, its
    closed loop; returns the epoch's log row."""
    config = run.train_config
    train_loss = _train_epoch(
        run.model, run.ema, run.optimizer, run.windows.train, config, epoch, run.schedule, run.generator, run.device
    )
    run.ema.copy_to(run.ema_model.parameters())
    run.ema_model.eval()
    val = run.windows.val
    row = {
        "epoch": epoch,
        "steps": (epoch + 1) * run.steps_per_epoch,
        "train_loss": train_loss,
        "val_loss": validation_loss(run.ema_model, val, 256, run.device) if val is not None else math.nan,
        "lr": run.optimizer.param_groups[0]["lr"],
    }
    if _rolls_out(config, epoch, scorer):
        row.update(scorer.score(run.ema_model, run.windows.normalizer))
    return row


def _rolls_out(config: TrainConfig, epoch: int, scorer: RolloutScorer | None) -> bool:
    return scorer is not None and ((epoch + 1) % config.rollout_every == 0 or epoch == config.epochs - 1)


def _checkpoint(run: _Run, epoch: int, row: dict, best: dict | None, scorer: RolloutScorer | None) -> dict | None:
    """Write ``last/``, and ``best/`` when this epoch is the best so far; returns the best row."""
    meta = {**run.extra, "epoch": epoch}
    save_checkpoint(run.out_dir / "last", run.ema_model, run.method, run.windows.normalizer, meta)
    selectable = _rolls_out(run.train_config, epoch, scorer) or scorer is None
    if selectable and _is_better(row, best, scorer is not None):
        selected = {**meta, "selected_by": _rule(scorer)}
        save_checkpoint(run.out_dir / "best", run.ema_model, run.method, run.windows.normalizer, selected)
        return row
    return best


def _resume(
    state_path: Path, settings: dict, out_dir: Path, model, ema, optimizer, generator
) -> tuple[list, dict | None]:
    """Restore an interrupted run's state (weights, EMA, optimiser, random streams) into the given objects;
    returns its log rows and best row, or nothing when there is no state to resume."""
    if not state_path.exists():
        return [], None
    try:
        state = torch.load(state_path, weights_only=True)  # tensors and plain data only, never code
        stored = json.loads(state["settings"])
    except Exception as err:  # noqa: BLE001 - a truncated or foreign file fails inside torch's unpickler
        raise ConfigError(
            f"{state_path} cannot be read ({type(err).__name__}): delete it to start the run afresh"
        ) from err
    if stored.get("data_digest") != settings["data_digest"]:
        raise DatasetError(
            f"{out_dir}: the dataset changed since this run started (episode index "
            f"{str(stored.get('data_digest'))[:12]} -> {settings['data_digest'][:12]}): resuming would refit the "
            "normaliser and redraw the validation episodes; train into another --out or restore the dataset"
        )
    if stored != json.loads(json.dumps(settings)):
        raise ConfigError(
            f"{out_dir} holds a training run with other settings; choose another --out or delete it "
            f"(stored train_config: {stored['train_config']})"
        )
    model.load_state_dict(state["model"])
    ema.load_state_dict(state["ema"])
    optimizer.load_state_dict(state["optimizer"])
    generator.set_state(state["generator"])
    torch.set_rng_state(state["torch_rng"])
    return json.loads(state["log"]), json.loads(state["best"])


def _rule(scorer: RolloutScorer | None) -> str:
    """How ``best/`` was chosen, in the words its ``config.json`` records."""
    if scorer is None:
        return "validation loss"
    rule = MetricsConfig()
    cost = f"AHF + {rule.max_force_n:g} N x fraction of doors left below {rule.success_angle_deg:g} deg"
    regime = scorer.regime.describe()
    return f"lowest rollout cost ({cost}) on {len(scorer.scenarios)} val scenarios" + (f", {regime}" if regime else "")


def _save_state(path: Path, model, ema, optimizer, generator, settings, log_rows, best) -> None:
    """Everything a resumed run needs, written atomically (a kill mid-write keeps the previous epoch's)."""
    state = {
        "model": model.state_dict(),
        "ema": ema.state_dict(),
        "optimizer": optimizer.state_dict(),
        "generator": generator.get_state(),
        "torch_rng": torch.get_rng_state(),
        "settings": json.dumps(settings),
        "log": json.dumps(log_rows),
        "best": json.dumps(best),
    }
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


def _write_log(path: Path, rows: list[dict]) -> None:
    with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
        # Rows without a rollout lack its columns (``rollout_every`` > 1): the header is the union.
        writer = csv.DictWriter(f, fieldnames=list(dict.fromkeys(key for row in rows for key in row)))
        writer.writeheader()
        writer.writerows(rows)

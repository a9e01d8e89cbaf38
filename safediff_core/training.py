"""Training of every learned planner (SafeDiff V+T and V, and the baselines) on dataset windows.

All methods share this loop, the recipe of their profile, the EMA, the rollout-based checkpoint
selection and the resumable state; only ``model.compute_loss`` differs (denoising MSE for the
diffusion methods, MSE for See-Hear-Feel, L1 + KL for Haptic-ACT).

Two recipes (:func:`train_config_for_profile`):

* ``paper``: the paper's AdamW at lr 1e-4, x 0.985 per epoch, batch 256, 500 epochs.
* ``cpu`` (profiles smoke / quick / full): the same AdamW and EMA, but batch 64 and lr 1e-3 with a
  linear warm-up and a cosine decay to zero. The paper's recipe assumes ~10^5 optimiser steps; a
  2-core CPU gives a few thousand in a ``make reproduce`` budget. Measured on the quick dataset
  with 4 minutes of training each: lr 1e-4 / batch 256 (314 steps) left the EMA model at a
  validation loss of 0.53 and plans 125 mm off; lr 1e-3 / batch 64 (~1000 steps) reached 0.02
  and 5 mm. Cosine rather than exponential decay because a run of a few epochs should end at a
  small learning rate whatever its length.

The EMA (0.995) uses the usual warm-up ``min(0.995, (1 + n) / (10 + n))`` (``diffusers.EMAModel``): a
plain 0.995 average would still hold 20% of the random initial weights after 300 steps.

Every epoch logs the training loss, the EMA model's validation loss and a closed-loop **rollout
score** on the ``val`` scenarios (seen doors, seeds of their own) to ``train_log.csv``, and writes
``last/``; ``best/`` keeps the epoch with the best rollout (highest SuR, then lowest AHF), as
Diffusion Policy recommends: the denoising loss barely tracks task success. The full training state
is saved after each epoch, so an interrupted run resumes where it stopped. Device: CUDA when
present, else CPU.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from tqdm.auto import tqdm

from safediff_core.data.generate import load_index
from safediff_core.data.windows import WindowDataset, split_episodes
from safediff_core.models.checkpoint import resolve_checkpoint_dir, save_checkpoint
from safediff_core.models.common import PlanIOConfig
from safediff_core.models.diffusion import DiffusionConfig
from safediff_core.models.registry import build_model, default_config

TRAIN_STATE_FILE = "training_state.pt"


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings; the defaults are the paper's (see the module docstring for ``cpu``)."""

    epochs: int = 50
    batch_size: int = 256
    lr: float = 1e-4
    lr_schedule: str = "exponential"
    """``"exponential"``: x ``lr_decay`` after every epoch (the paper); ``"cosine"``: to zero at the end."""
    lr_decay: float = 0.985
    warmup_steps: int = 0
    """Linear learning-rate warm-up (optimiser steps)."""
    ema_decay: float = 0.995
    weight_decay: float = 1e-6
    val_fraction: float = 0.1
    rollout_episodes: int = 4
    """Closed-loop ``val`` episodes per epoch for checkpoint selection (0: select by validation loss)."""
    rollout_every: int = 1
    """Roll out every this many epochs (and always after the last one); ``best/`` is chosen among
    the epochs that were rolled out (Diffusion Policy's ``rollout_every``)."""
    seed: int = 0
    threads: int = 2
    """Torch intra-op threads on the CPU."""

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "threads", "rollout_every"):
            if getattr(self, name) <= 0:
                raise ValueError(f"TrainConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.lr_schedule not in ("exponential", "cosine"):
            raise ValueError(f"TrainConfig.lr_schedule must be 'exponential' or 'cosine', got {self.lr_schedule!r}")
        if not 0 < self.lr_decay <= 1 or not 0 < self.ema_decay < 1:
            raise ValueError("TrainConfig.lr_decay must lie in (0, 1] and ema_decay in (0, 1)")
        if self.warmup_steps < 0 or self.rollout_episodes < 0:
            raise ValueError("TrainConfig.warmup_steps and rollout_episodes must be >= 0")


CPU_RECIPE = {"batch_size": 64, "lr": 1e-3, "lr_schedule": "cosine", "warmup_steps": 200}
ROLLOUT_EPISODES = {"smoke": 1, "quick": 8, "full": 16, "paper": 32}
"""Closed-loop validation episodes per epoch. Four at ``quick`` picked the wrong checkpoint: their
ranking of V+T's first and last epochs was the reverse of the 40-scenario test set's."""


def train_config_for_profile(profile_name: str, proxy: bool = False, **overrides) -> TrainConfig:
    """The recipe of a profile: the paper's at ``paper``, the CPU recipe below it; ``overrides`` win.

    ``proxy``: the recipe of the real-proxy trainings (Table 2 analogue): ``profile.proxy_epochs``
    epochs over the ~10x smaller data, rolled out every fifth epoch so the rollouts (whose cost does
    not shrink with the data) stay a fraction of the run.
    """
    from safediff_core.profiles import get_profile

    profile = get_profile(profile_name)
    values = {"epochs": profile.train_epochs, "rollout_episodes": ROLLOUT_EPISODES.get(profile.name, 4)}
    if proxy:
        values.update(epochs=profile.proxy_epochs, rollout_every=min(5, profile.proxy_epochs))
    if profile.name != "paper":
        values.update(CPU_RECIPE)
    values.update({k: v for k, v in overrides.items() if v is not None})
    return TrainConfig(**values)


def _device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def assemble_batch(
    tensors: dict[str, torch.Tensor], index: torch.Tensor, device: torch.device
) -> dict[str, torch.Tensor]:
    """Rows ``index`` of the in-memory split, images as float (B, 3, H, W) in [0, 1] (also what
    :mod:`safediff_core.train_profile` times)."""
    return {
        "image": tensors["image"][index].to(device).permute(0, 3, 1, 2).float().div_(255.0),
        "state": tensors["state"][index].to(device),
        "force_history": tensors["force_history"][index].to(device),
        "label": tensors["label"][index].to(device),
    }


@torch.no_grad()
def _validation_loss(model: torch.nn.Module, tensors: dict, batch_size: int, device: torch.device) -> float:
    devices = [device] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(12345)  # the same noise draws every epoch, so the curve compares like with like
        total, n = 0.0, len(tensors["label"])
        for start in range(0, n, batch_size):
            index = torch.arange(start, min(start + batch_size, n))
            total += float(model.compute_loss(assemble_batch(tensors, index, device))) * len(index)
    return total / max(n, 1)


class _RolloutScorer:
    """Closed-loop episodes of the current EMA model on validation scenarios (the same ones every epoch)."""

    def __init__(self, episodes: int, seed: int, split: str = "val") -> None:
        from safediff_core.domains import split_env_config
        from safediff_core.env import DoorOpeningEnv
        from safediff_core.scenarios import scenario_set

        self.scenarios = scenario_set(split, episodes, seed)
        self.env = DoorOpeningEnv(split_env_config(split))

    def score(self, model: torch.nn.Module, normalizer) -> dict[str, float]:
        import pandas as pd

        from safediff_core.metrics import compute_metrics
        from safediff_core.policies import run_episode
        from safediff_core.policies.learned import LearnedPlanner

        planner = LearnedPlanner.for_model(model, normalizer)
        traces = [
            run_episode(self.env, planner, seed=s.seed, door_id=s.door_id, episode=s.index).trace
            for s in self.scenarios
        ]
        metrics = compute_metrics(pd.concat(traces, ignore_index=True))
        return {"rollout_SuR": metrics["SuR"], "rollout_AHF": metrics["AHF"], "rollout_MHF": metrics["MHF"]}

    def close(self) -> None:
        self.env.close()


def _episode_subset(index, fraction: float):
    """The first ``fraction`` of a split's episodes by scenario index (at least two: one to validate)."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    index = index.sort_values("index")
    return index.head(max(2, int(round(fraction * len(index)))))


def _load_init(init_from: Path, method: str, model_config: PlanIOConfig):
    """The model and normaliser fine-tuning starts from; another method or architecture is refused."""
    from safediff_core.models.checkpoint import load_checkpoint

    model, normalizer, _ = load_checkpoint(init_from, method, model_config)
    return model, normalizer


def _is_better(row: dict, best: dict | None, by_rollout: bool) -> bool:
    if best is None:
        return True
    if by_rollout:
        return (row["rollout_SuR"], -row["rollout_AHF"]) > (best["rollout_SuR"], -best["rollout_AHF"])
    return row["val_loss"] < best["val_loss"] or math.isnan(best["val_loss"])


def _lr_factor(config: TrainConfig, step: int, total_steps: int, steps_per_epoch: int) -> float:
    warm = min(1.0, (step + 1) / config.warmup_steps) if config.warmup_steps else 1.0
    if config.lr_schedule == "cosine":
        return warm * 0.5 * (1.0 + math.cos(math.pi * min(step, total_steps) / max(total_steps, 1)))
    return warm * config.lr_decay ** (step // steps_per_epoch)


def train_planner(
    dataset_dir: Path,
    out_dir: Path,
    method: str = "safediff",
    model_config: PlanIOConfig | None = None,
    train_config: TrainConfig | None = None,
    diffusion_config: DiffusionConfig | None = None,
    progress: bool = True,
    split: str = "train",
    fraction: float = 1.0,
    init_from: Path | None = None,
    add: tuple[Path, ...] = (),
) -> dict:
    """Train ``method`` on ``split`` of ``dataset_dir``; checkpoints go to ``out_dir``.

    ``fraction`` < 1 trains on the first ``fraction`` of the split's episodes (by scenario index, so
    20% of 110 is always the same 22). ``init_from`` (a run directory or checkpoint folder) is
    **fine-tuning**: the weights and the normaliser of that checkpoint are the starting point (the
    normaliser is kept, since the weights were learned in its units), its method and architecture
    must be this run's. The closed-loop rollouts that pick ``best/`` run in the split's own domain
    (``proxy_val`` for ``proxy_train``).

    ``add``: split folders (e.g. ``DATASET/onpolicy``) whose every episode joins the training windows
    (never the validation episodes), in the main split's normalised units: DAgger's aggregated data.

    If ``out_dir`` holds the training state of an interrupted run with the same settings, training
    resumes after its last finished epoch; a run directory of other settings is refused.
    """
    from diffusers.training_utils import EMAModel

    from safediff_core.domains import domain_of_split

    train_config = train_config or TrainConfig()
    model_config = default_config(method, model_config)
    torch.manual_seed(train_config.seed)
    torch.set_num_threads(train_config.threads)
    device = _device()
    episodes = _episode_subset(load_index(dataset_dir, split), fraction)
    train_ids, val_ids = split_episodes(episodes, train_config.val_fraction, train_config.seed)
    init = _load_init(init_from, method, model_config) if init_from is not None else None
    train_set = WindowDataset(dataset_dir, split, train_ids, normalizer=init[1] if init else None)
    normalizer = train_set.normalizer
    train_tensors = train_set.tensors()
    for folder in map(Path, add):
        added = WindowDataset(folder.parent, folder.name, normalizer=normalizer).tensors()
        train_tensors = {k: torch.cat([train_tensors[k], added[k]]) for k in train_tensors}
    val_tensors = WindowDataset(dataset_dir, split, val_ids, normalizer=normalizer).tensors() if val_ids else None
    model = build_model(method, model_config, diffusion_config).to(device)
    if init is not None:
        model.load_state_dict(init[0].state_dict())
    ema_model = build_model(method, model_config, diffusion_config).to(device)
    ema = EMAModel(model.parameters(), decay=train_config.ema_decay)
    optimizer = torch.optim.AdamW(model.parameters(), lr=train_config.lr, weight_decay=train_config.weight_decay)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    settings = {
        "method": method,
        "model_config": dataclasses.asdict(model_config),
        "diffusion_config": dataclasses.asdict(model.diffusion_config) if model.stochastic else None,
        "train_config": dataclasses.asdict(train_config),
        "dataset": str(Path(dataset_dir).resolve()),
        "split": split,
        "fraction": fraction,
        "init_from": str(resolve_checkpoint_dir(Path(init_from)).resolve()) if init_from is not None else None,
        **({"add": [str(Path(f).resolve()) for f in add]} if add else {}),
    }
    extra = {
        "train_config": settings["train_config"],
        "dataset": str(dataset_dir),
        "split": split,
        "fraction": fraction,
        "init_from": settings["init_from"],
        **({"add": settings["add"]} if add else {}),
        "train_episodes": len(train_ids),
        "val_episodes": len(val_ids),
    }
    generator = torch.Generator().manual_seed(train_config.seed)
    n = len(train_tensors["state"])
    steps_per_epoch = max(1, n // train_config.batch_size)
    total_steps = steps_per_epoch * train_config.epochs
    log_rows: list[dict] = []
    best: dict | None = None
    first_epoch, elapsed = 0, 0.0
    state_path = out_dir / TRAIN_STATE_FILE
    if state_path.exists():
        state = torch.load(state_path, weights_only=True)  # tensors and plain data only, never code
        stored = json.loads(state["settings"])
        if stored != json.loads(json.dumps(settings)):
            raise ValueError(
                f"{out_dir} holds a training run with other settings; choose another --out or delete it "
                f"(stored train_config: {stored['train_config']})"
            )
        model.load_state_dict(state["model"])
        ema.load_state_dict(state["ema"])
        optimizer.load_state_dict(state["optimizer"])
        generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        log_rows = json.loads(state["log"])
        best = json.loads(state["best"])
        first_epoch, elapsed = len(log_rows), log_rows[-1]["seconds"] if log_rows else 0.0
    scorer = None
    if train_config.rollout_episodes:
        scorer = _RolloutScorer(train_config.rollout_episodes, train_config.seed, domain_of_split(split).val_split)
    start = time.perf_counter() - elapsed
    epochs = tqdm(
        range(first_epoch, train_config.epochs),
        desc=f"train {method}",
        disable=not progress,
        initial=first_epoch,
        total=train_config.epochs,
    )
    try:
        for epoch in epochs:
            model.train()
            losses = []
            order = torch.randperm(n, generator=generator)
            for i in range(steps_per_epoch):
                step = epoch * steps_per_epoch + i
                for group in optimizer.param_groups:
                    group["lr"] = train_config.lr * _lr_factor(train_config, step, total_steps, steps_per_epoch)
                index = order[i * train_config.batch_size : (i + 1) * train_config.batch_size]
                loss = model.compute_loss(assemble_batch(train_tensors, index, device))
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                ema.step(model.parameters())
                losses.append(loss.item())
            ema.copy_to(ema_model.parameters())
            ema_model.eval()
            row = {
                "epoch": epoch,
                "steps": (epoch + 1) * steps_per_epoch,
                "train_loss": sum(losses) / len(losses),
                "val_loss": (
                    _validation_loss(ema_model, val_tensors, 256, device) if val_tensors is not None else math.nan
                ),
                "lr": optimizer.param_groups[0]["lr"],
            }
            rolled_out = scorer is not None and (
                (epoch + 1) % train_config.rollout_every == 0 or epoch == train_config.epochs - 1
            )
            if rolled_out:
                row.update(scorer.score(ema_model, normalizer))
            row["seconds"] = time.perf_counter() - start
            log_rows.append(row)
            epochs.set_postfix(
                {k: f"{row[k]:.3g}" for k in ("train_loss", "val_loss", "rollout_SuR", "rollout_AHF") if k in row}
            )
            meta = {**extra, "epoch": epoch}
            save_checkpoint(out_dir / "last", ema_model, method, normalizer, meta)
            if (rolled_out or scorer is None) and _is_better(row, best, scorer is not None):
                best = row
                save_checkpoint(out_dir / "best", ema_model, method, normalizer, {**meta, "selected_by": _rule(scorer)})
            _write_log(out_dir / "train_log.csv", log_rows)
            _save_state(state_path, model, ema, optimizer, generator, settings, log_rows, best)
    finally:
        if scorer is not None:
            scorer.close()
    return {
        "method": method,
        "epochs": train_config.epochs,
        "windows": n,
        "best": best,
        "seconds": log_rows[-1]["seconds"] if log_rows else 0.0,
        "log": log_rows,
    }


@dataclass(frozen=True)
class TrainingData:
    """What a run trains on: a split of a dataset folder, a leading fraction of it, the checkpoint
    it is fine-tuned from (``None``: from scratch) and split folders added whole (on-policy data)."""

    dataset_dir: Path
    split: str = "train"
    fraction: float = 1.0
    init_from: Path | None = None
    add: tuple[Path, ...] = ()

    @property
    def proxy(self) -> bool:
        """Real-proxy data get the real-proxy recipe (:func:`train_config_for_profile`)."""
        from safediff_core.profiles import SPLIT_DOMAIN

        return SPLIT_DOMAIN[self.split] == "real_proxy"


def run_dir_for(
    artifacts_dir: Path, profile: str, method: str, data: TrainingData | Path, seed: int = 0
) -> Path:
    """Where the notebooks keep a profile's run of ``method``: ``artifacts/<profile>/runs/<method>-<fingerprint>``.

    The fingerprint covers the dataset folder, split, fraction and initial checkpoint, the model and
    the training recipe, so notebooks 02 and 03 (and the benchmark) share one run, and a changed
    recipe never resumes an old one.
    """
    data = data if isinstance(data, TrainingData) else TrainingData(Path(data))
    config = train_config_for_profile(profile, proxy=data.proxy, seed=seed)
    model_config = default_config(method)
    init = resolve_checkpoint_dir(Path(data.init_from)).parent.name if data.init_from is not None else None
    key = [method, Path(data.dataset_dir).name, dataclasses.asdict(model_config), dataclasses.asdict(config)]
    if data != TrainingData(data.dataset_dir):
        key += [data.split, data.fraction, init]
    if data.add:
        key += [f"{Path(f).parent.name}/{Path(f).name}" for f in data.add]
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:8]
    return Path(artifacts_dir) / profile / "runs" / f"{method}-{digest}"


def train_for_profile(
    data: TrainingData | Path, artifacts_dir: Path, profile: str, method: str, seed: int = 0, progress: bool = True
) -> Path:
    """Train ``method`` with the profile's recipe unless its run is complete; returns the run folder."""
    data = data if isinstance(data, TrainingData) else TrainingData(Path(data))
    run_dir = run_dir_for(artifacts_dir, profile, method, data, seed)
    config = train_config_for_profile(profile, proxy=data.proxy, seed=seed)
    if (run_dir / "best").exists() and len(read_train_log(run_dir)) >= config.epochs:
        return run_dir
    train_planner(
        data.dataset_dir,
        run_dir,
        method,
        train_config=config,
        progress=progress,
        split=data.split,
        fraction=data.fraction,
        init_from=data.init_from,
        add=data.add,
    )
    return run_dir


def read_train_log(run_dir: Path):
    """``train_log.csv`` of a run as a DataFrame (empty when the run has not finished an epoch)."""
    import pandas as pd

    path = Path(run_dir) / "train_log.csv"
    return pd.read_csv(path) if path.exists() else pd.DataFrame()


def _rule(scorer: _RolloutScorer | None) -> str:
    return "rollout (SuR, then AHF) on val scenarios" if scorer is not None else "validation loss"


def _save_state(path: Path, model, ema, optimizer, generator, settings, log_rows, best) -> None:
    """Everything a resumed run needs, written atomically (a kill mid-write keeps the previous epoch's)."""
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(
        {
            "model": model.state_dict(),
            "ema": ema.state_dict(),
            "optimizer": optimizer.state_dict(),
            "generator": generator.get_state(),
            "torch_rng": torch.get_rng_state(),
            "settings": json.dumps(settings),
            "log": json.dumps(log_rows),
            "best": json.dumps(best),
        },
        tmp,
    )
    os.replace(tmp, path)


def _write_log(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as f:
        # Rows without a rollout lack its columns (``rollout_every`` > 1): the header is the union.
        writer = csv.DictWriter(f, fieldnames=list(dict.fromkeys(key for row in rows for key in row)))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)

"""Training of the diffusion planners (SafeDiff V+T and V) on dataset windows.

AdamW with the paper's learning rate (1e-4) and per-epoch decay (x 0.985), EMA of the weights
(0.995) for evaluation and checkpoints, batch 256 where memory allows. Every epoch logs the training
loss and the EMA model's validation loss to ``train_log.csv`` and writes ``last/``; ``best/`` keeps the
epoch with the lowest validation loss. Device: CUDA when present, else CPU.
"""

from __future__ import annotations

import csv
import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn
from tqdm.auto import tqdm

from safediff_core.data.generate import load_index
from safediff_core.data.windows import WindowDataset, split_episodes
from safediff_core.models.checkpoint import save_checkpoint
from safediff_core.models.diffusion import BATCH_KEYS, ConditionalDiffusion, DiffusionConfig
from safediff_core.models.safediff import SafeDiffConfig

DIFFUSION_METHODS = {"safediff": True, "safediff_v": False}
"""Trainable diffusion methods and whether they use tactile calibration."""


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings; defaults are the paper's."""

    epochs: int = 50
    batch_size: int = 256
    lr: float = 1e-4
    lr_decay: float = 0.985
    """Multiplied into the learning rate after every epoch (the paper's schedule)."""
    ema_decay: float = 0.995
    weight_decay: float = 1e-6
    val_fraction: float = 0.1
    seed: int = 0
    threads: int = 2
    """Torch intra-op threads on the CPU."""

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "threads"):
            if getattr(self, name) <= 0:
                raise ValueError(f"TrainConfig.{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.lr_decay <= 1 or not 0 < self.ema_decay < 1:
            raise ValueError("TrainConfig.lr_decay must lie in (0, 1] and ema_decay in (0, 1)")


def _device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def _batches(dataset: WindowDataset, batch_size: int, generator: torch.Generator | None):
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=batch_size, shuffle=generator is not None, generator=generator, drop_last=False
    )
    for batch in loader:
        yield {k: batch[k] for k in BATCH_KEYS}


@torch.no_grad()
def _validation_loss(model: torch.nn.Module, dataset: WindowDataset, batch_size: int, device: torch.device) -> float:
    torch.manual_seed(12345)  # the same noise draws every epoch, so the curve compares like with like
    total, count = 0.0, 0
    for batch in _batches(dataset, batch_size, None):
        batch = {k: v.to(device) for k, v in batch.items()}
        total += float(model.compute_loss(batch)) * len(batch["label"])
        count += len(batch["label"])
    return total / max(count, 1)


def train_diffusion(
    dataset_dir: Path,
    out_dir: Path,
    method: str = "safediff",
    model_config: SafeDiffConfig | None = None,
    train_config: TrainConfig | None = None,
    diffusion_config: DiffusionConfig | None = None,
    progress: bool = True,
) -> dict:
    """Train ``method`` on the ``train`` split of ``dataset_dir``; checkpoints go to ``out_dir``."""
    if method not in DIFFUSION_METHODS:
        raise ValueError(f"train_diffusion trains {sorted(DIFFUSION_METHODS)}, not {method!r}")
    train_config = train_config or TrainConfig()
    model_config = dataclasses.replace(model_config or SafeDiffConfig(), tactile=DIFFUSION_METHODS[method])
    torch.manual_seed(train_config.seed)
    torch.set_num_threads(train_config.threads)
    device = _device()
    train_ids, val_ids = split_episodes(load_index(dataset_dir, "train"), train_config.val_fraction, train_config.seed)
    train_set = WindowDataset(dataset_dir, "train", train_ids)
    val_set = WindowDataset(dataset_dir, "train", val_ids, normalizer=train_set.normalizer) if val_ids else None
    model = ConditionalDiffusion(model_config, diffusion_config).to(device)
    ema = AveragedModel(model, multi_avg_fn=get_ema_multi_avg_fn(train_config.ema_decay))
    optimizer = torch.optim.AdamW(model.parameters(), lr=train_config.lr, weight_decay=train_config.weight_decay)
    schedule = torch.optim.lr_scheduler.ExponentialLR(optimizer, gamma=train_config.lr_decay)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    extra = {
        "train_config": dataclasses.asdict(train_config),
        "dataset": str(dataset_dir),
        "train_episodes": len(train_ids),
        "val_episodes": len(val_ids),
    }
    log_rows, best, start = [], float("inf"), time.perf_counter()
    generator = torch.Generator().manual_seed(train_config.seed)
    epochs = tqdm(range(train_config.epochs), desc=f"train {method}", disable=not progress)
    for epoch in epochs:
        model.train()
        losses = []
        for batch in _batches(train_set, train_config.batch_size, generator):
            loss = model.compute_loss({k: v.to(device) for k, v in batch.items()})
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            ema.update_parameters(model)
            losses.append(loss.item())
        schedule.step()
        ema_model = ema.module.eval()
        val = _validation_loss(ema_model, val_set, train_config.batch_size, device) if val_set else float("nan")
        row = {
            "epoch": epoch,
            "train_loss": sum(losses) / len(losses),
            "val_loss": val,
            "lr": optimizer.param_groups[0]["lr"],
            "seconds": time.perf_counter() - start,
        }
        log_rows.append(row)
        epochs.set_postfix(train=f"{row['train_loss']:.4f}", val=f"{val:.4f}")
        save_checkpoint(out_dir / "last", ema_model, method, train_set.normalizer, {**extra, "epoch": epoch})
        improved = val_set is None or val < best  # without a validation split, the latest epoch is best
        if improved:
            best = val
            save_checkpoint(out_dir / "best", ema_model, method, train_set.normalizer, {**extra, "epoch": epoch})
        _write_log(out_dir / "train_log.csv", log_rows)
    return {
        "method": method,
        "epochs": train_config.epochs,
        "windows": len(train_set),
        "best_val_loss": best,
        "seconds": time.perf_counter() - start,
        "log": log_rows,
    }


def _write_log(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)

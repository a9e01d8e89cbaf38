"""Training windows for the learned planners: (image, state, force history) -> the next L safe states.

Each window is one control tick of a demonstration. The windows are normalised with a
:class:`~safediff_core.models.normalizer.Normalizer` fitted on the training episodes only (it is part
of every checkpoint, so it lives with the models); the train/validation split is by episode.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from safediff_core.data.index import load_index
from safediff_core.data.storage import read_shard
from safediff_core.errors import ConfigError
from safediff_core.models.normalizer import Normalizer


def split_episodes(index: pd.DataFrame, val_fraction: float = 0.1, seed: int = 0) -> tuple[list[int], list[int]]:
    """Train/validation split **by episode** (never by window, which would leak near-duplicates)."""
    if not 0.0 <= val_fraction < 1.0:
        raise ConfigError(f"val_fraction must lie in [0, 1), got {val_fraction}")
    episodes = np.sort(index["index"].to_numpy())
    rng = np.random.default_rng(seed)
    n_val = int(round(val_fraction * len(episodes)))
    val = set(rng.choice(episodes, size=n_val, replace=False).tolist()) if n_val else set()
    return [int(e) for e in episodes if e not in val], sorted(int(e) for e in val)


class WindowDataset:
    """A torch ``Dataset`` (map-style) of training windows from one split's shards, held in memory.

    Each item: ``image`` (3, H, W) float32 in [0, 1], ``state`` (27,), ``force_history`` (K, 3) and
    ``label`` (L, 7), normalised; ``episode`` and ``step`` say where it came from.
    """

    def __init__(
        self, dataset_dir: Path, split: str, episodes: list[int] | None = None, normalizer: Normalizer | None = None
    ) -> None:
        index = load_index(dataset_dir, split)
        wanted = set(index["index"].tolist() if episodes is None else episodes)
        parts: dict[str, list[np.ndarray]] = {k: [] for k in ("images", "states", "force_histories", "labels")}
        episode_ids, steps = [], []
        for shard_id in sorted(index["shard"].unique()):
            shard = read_shard(
                Path(dataset_dir) / split / f"shard_{shard_id:05d}.zarr",
                arrays=("images", "states", "force_histories", "labels"),
            )
            starts = np.concatenate([[0], shard["episode_ends"][:-1]])
            for record, start, end in zip(shard["episodes"], starts, shard["episode_ends"], strict=True):
                if record["index"] not in wanted:
                    continue
                for key in parts:
                    parts[key].append(shard[key][start:end])
                episode_ids.append(np.full(end - start, record["index"]))
                steps.append(np.arange(end - start))
        if not episode_ids:
            raise ConfigError(f"no episodes of {sorted(wanted)[:5]}... in split {split!r} of {dataset_dir}")
        self.images = np.concatenate(parts["images"])
        self.states = np.concatenate(parts["states"])
        self.force_histories = np.concatenate(parts["force_histories"])
        self.labels = np.concatenate(parts["labels"])
        self.episode = np.concatenate(episode_ids)
        self.step = np.concatenate(steps)
        self.normalizer = normalizer or Normalizer.fit(self.states, self.labels, self.force_histories)

    def __len__(self) -> int:
        return len(self.states)

    def tensors(self) -> dict:
        """The whole split as normalised torch tensors (images stay uint8, (N, H, W, 3)).

        Training draws batches by indexing these directly: going through ``__getitem__`` and a
        ``DataLoader`` one window at a time cost ~40% of a CPU training step in our measurements.
        """
        import torch

        n = self.normalizer
        return {
            "image": torch.from_numpy(np.ascontiguousarray(self.images)),
            "state": torch.from_numpy(n.normalize_state(self.states)),
            "force_history": torch.from_numpy(n.normalize_force(self.force_histories)),
            "label": torch.from_numpy(n.normalize_label(self.labels, self.states)),
        }

    def __getitem__(self, i: int) -> dict:
        import torch

        n = self.normalizer
        return {
            "image": torch.from_numpy(
                np.ascontiguousarray(self.images[i].transpose(2, 0, 1), dtype=np.float32) / 255.0
            ),
            "state": torch.from_numpy(n.normalize_state(self.states[i])),
            "force_history": torch.from_numpy(n.normalize_force(self.force_histories[i])),
            "label": torch.from_numpy(n.normalize_label(self.labels[i], self.states[i])),
            "episode": int(self.episode[i]),
            "step": int(self.step[i]),
        }

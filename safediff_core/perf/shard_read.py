"""What the shard checksums cost: reading a ``quick``-size shard with its arrays verified against
their SHA-256, against the same read without the check (what a read cost before shards recorded
checksums), and what ``generate``'s completeness scan of a whole ``quick`` dataset costs now that it
reads and verifies every array instead of ``episode_ends`` alone.

The shard is synthetic (random values of the real shapes and dtypes, 16 episodes of 45 ticks at the
``quick`` image size), so the measurement needs no simulator and no dataset on disk; compression of
random values is the worst case for the read and leaves the checksum's share of it the smallest.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from safediff_core.data.schema import STEP_ARRAYS, Demonstration
from safediff_core.data.storage import read_shard, verify_shard, write_shard
from safediff_core.task.profiles import get_profile
from safediff_core.utils.measurement import median_ms

EPISODES_PER_SHARD = 16
TICKS = 45
"""About a ``quick`` demonstration's length (40 degrees at the demonstrator's pace)."""


def synthetic_shard(folder: Path, image_size: int = 64, horizon: int = 16, history: int = 8, seed: int = 0) -> Path:
    """Write one shard of :data:`EPISODES_PER_SHARD` random episodes of the real shapes; returns its path."""
    rng = np.random.default_rng(seed)
    demos = [
        Demonstration(
            params=None,
            images=rng.integers(0, 256, (TICKS, image_size, image_size, 3), dtype=np.uint8),
            states=rng.normal(size=(TICKS, 27)).astype(np.float32),
            force_histories=rng.normal(size=(TICKS, history, 3)).astype(np.float32),
            door_angles=rng.random(TICKS).astype(np.float32),
            labels=rng.normal(size=(TICKS, horizon, 7)).astype(np.float32),
            actions=rng.normal(size=(TICKS, 7)).astype(np.float32),
            offsets=rng.normal(size=(TICKS, 3)).astype(np.float32),
            harmful=rng.random(TICKS).astype(np.float32),
            effective=rng.random(TICKS).astype(np.float32),
        )
        for _ in range(EPISODES_PER_SHARD)
    ]
    path = Path(folder) / "shard_00000.zarr"
    write_shard(path, demos, [{"index": i} for i in range(EPISODES_PER_SHARD)], "synthetic")
    return path


def _read_without_checksums(path: Path) -> dict:
    """Every array of a shard read as :func:`read_shard` did before shards recorded checksums (format 4):
    open, check every array's chunks are all stored, read."""
    import zarr

    group = zarr.open_group(str(path), mode="r")
    dict(group.attrs)
    names = (*STEP_ARRAYS, "episode_ends")
    if any(group[name].nchunks_initialized != group[name].nchunks for name in names):
        raise RuntimeError(f"{path} lacks a chunk")
    return {name: np.asarray(group[name][:]) for name in names}


def shard_read_cost(repeats: int = 20) -> dict:
    """Median read times of one shard (ms), verified and not, their ratio, and the scan of a ``quick``
    training split before (``episode_ends`` only) and now (every array verified)."""
    with tempfile.TemporaryDirectory(prefix="safediff-shard-read-") as folder:
        path = synthetic_shard(Path(folder))
        verified = median_ms(lambda: read_shard(path), repeats, warmup=True)
        plain = median_ms(lambda: _read_without_checksums(path), repeats, warmup=True)
        ends_only = median_ms(lambda: read_shard(path, arrays=("episode_ends",)), repeats, warmup=True)
        scan = median_ms(lambda: verify_shard(path), repeats, warmup=True)
        size_mb = sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6
    shards = -(-get_profile("quick").train_episodes // EPISODES_PER_SHARD)
    return {
        "shard_mb_on_disk": size_mb,
        "read_ms_verified": verified,
        "read_ms_unverified": plain,
        "verified_over_unverified": verified / plain,
        "quick_train_shards": shards,
        "quick_scan_s_before": shards * ends_only / 1e3,
        "quick_scan_s_now": shards * scan / 1e3,
    }


def shard_read_markdown(record: dict) -> str:
    f = record["figures"]
    machine = record["machine"]
    return "\n".join(
        [
            f"Reading one `quick`-size shard ({EPISODES_PER_SHARD} episodes of {TICKS} ticks, synthetic values, "
            f"{f['shard_mb_on_disk']:.1f} MB on disk), commit `{record['git_commit'][:12]}`, "
            f"{machine.get('cpu_count', '?')} cores ({machine.get('processor', '')}).",
            "",
            "| what | time |",
            "|---|---|",
            f"| read every array, verified against its SHA-256 | {f['read_ms_verified']:.1f} ms |",
            f"| read every array as before checksums (format 4's read) | {f['read_ms_unverified']:.1f} ms |",
            f"| ratio (target <= 1.5) | {f['verified_over_unverified']:.2f} |",
            f"| `generate`'s scan of a quick training split ({f['quick_train_shards']} shards), before: "
            f"`episode_ends` only | {f['quick_scan_s_before']:.2f} s |",
            f"| the same scan now: every array verified | {f['quick_scan_s_now']:.2f} s |",
            "",
        ]
    )

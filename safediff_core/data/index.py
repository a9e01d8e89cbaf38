"""The episode index of a generated split (``episodes.parquet``, one row per episode, readable with
pandas), the dataset's digest and its card (``DATASET.md``): what is known about a split without
loading its arrays."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd

from safediff_core.data.storage import FORMAT_VERSION, DatasetError, read_shard, shard_digest, shard_name
from safediff_core.utils.atomic import atomic_path, read_json_object, write_text_atomic


def build_index(split_dir: Path, fingerprint: str | None = None) -> pd.DataFrame:
    """Rebuild ``episodes.parquet`` (one row per episode) from the shards' records, atomically."""
    rows = []
    for path in sorted(Path(split_dir).glob("shard_*.zarr")):
        shard = read_shard(path, fingerprint, arrays=("episode_ends",))
        for record in shard["episodes"]:
            rows.append(
                {k: v for k, v in record.items() if k != "params"} | {"params_json": json.dumps(record["params"])}
            )
    index = pd.DataFrame(rows).sort_values("index").reset_index(drop=True)
    if index["index"].duplicated().any():
        raise DatasetError(f"{split_dir}: episode indices appear in more than one shard")
    write_index(index, Path(split_dir) / "episodes.parquet")
    return index


INDEX_DIGEST_KEY = b"safediff_index_sha256"
"""The parquet schema metadata key under which ``episodes.parquet`` records its own digest: parquet
does not checksum its pages by default, so without it a flipped byte would be read as another seed or
parameter."""


def write_index(index: pd.DataFrame, path: Path) -> None:
    """Write ``episodes.parquet`` atomically, with the digest of its content in its metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(index, preserve_index=False)
    digest = index_digest(table.to_pandas())
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), INDEX_DIGEST_KEY: digest.encode()})
    with atomic_path(Path(path)) as tmp:
        pq.write_table(table, tmp)


def read_index(path: Path) -> pd.DataFrame:
    """Read ``episodes.parquet``, refused in one line naming it unless its content matches its digest."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
        index = table.to_pandas()
    except Exception as err:  # noqa: BLE001 - a damaged file fails inside arrow in many ways
        raise DatasetError(f"{path} cannot be read ({type(err).__name__}): regenerate the split's index") from err
    recorded = (table.schema.metadata or {}).get(INDEX_DIGEST_KEY)
    if recorded is None:
        raise DatasetError(
            f"{path} records no checksum: it was written before dataset format {FORMAT_VERSION}; regenerate the split"
        )
    if recorded.decode(errors="replace") != index_digest(index):
        raise DatasetError(f"{path}: its content does not match its checksum: the file is damaged or was edited")
    return index


def load_index(dataset_dir: Path, split: str) -> pd.DataFrame:
    """The episode index of one split, with a clear error when it is missing."""
    path = Path(dataset_dir) / split / "episodes.parquet"
    if not path.exists():
        raise DatasetError(f"no index at {path}: generate the split first (python -m safediff_core generate ...)")
    return read_index(path)


def index_digest(index: pd.DataFrame) -> str:
    """SHA-256 of an episode index's content (which episodes, from which shards, with which seeds and
    parameters): cheap, and it changes whenever episodes are added, removed or regenerated differently."""
    rows = pd.util.hash_pandas_object(index.reset_index(drop=True), index=False).to_numpy()
    return hashlib.sha256(rows.tobytes() + ",".join(index.columns).encode()).hexdigest()


def content_digest(dataset_dir: Path, split: str) -> str:
    """SHA-256 of a split's index and the checksums every shard recorded of its arrays and records: it
    changes whenever an episode, an array or a record does, and reads no array (a resumed training
    compares it; the arrays themselves are checked against their checksums as they are read)."""
    index = load_index(dataset_dir, split)
    parts = [index_digest(index)]
    parts += [shard_digest(Path(dataset_dir) / split / shard_name(int(i))) for i in sorted(index["shard"].unique())]
    return hashlib.sha256(" ".join(parts).encode()).hexdigest()


def dataset_digest(split_dir: Path) -> str:
    """SHA-256 over every shard's decoded arrays, in order: equal digests mean identical data."""
    digest = hashlib.sha256()
    for path in sorted(Path(split_dir).glob("shard_*.zarr")):
        shard = read_shard(path)
        for name in sorted(k for k in shard if k != "episodes"):
            digest.update(name.encode())
            digest.update(np.ascontiguousarray(shard[name]).tobytes())
        digest.update(json.dumps(shard["episodes"], sort_keys=True).encode())
    return digest.hexdigest()


def _describe(series: pd.Series) -> str:
    return f"{series.min():.3g} / {series.mean():.3g} / {series.max():.3g}"


def read_generation(split_dir: Path) -> dict:
    """A split's ``generation.json`` (what generated or imported it, how many episodes), ``{}`` before
    the split is complete."""
    record = Path(split_dir) / "generation.json"
    if not record.exists():
        return {}
    return read_json_object(record, DatasetError, "delete it and run generate again")


def write_dataset_card(dataset_dir: Path) -> Path:
    """Write ``DATASET.md`` next to the data: sizes, distributions, how it was made."""
    dataset_dir = Path(dataset_dir)
    lines = [
        "# safediff dataset card",
        "",
        "Open SafeDoorManip-style demonstrations (the paper's SafeDoorManip50k was never released), generated by",
        "`safediff_core.data.generate`: the oracle's safe plan on the true handle arc, executed with 5-6 decaying",
        "perturbation cycles orthogonal to the arc (A = a exp(-k (t - t0)), a ~ U(3, 18) mm, k ~ U(1.2, 1.8) 1/s),",
        "recorded at 10 Hz. Label = the next L safe states; see `safediff_core/data/demonstrator.py`.",
        "",
        "| split | episodes | steps | shards | doors | size on disk (MB) | command |",
        "|---|---|---|---|---|---|---|",
    ]
    splits = []
    for split_dir in sorted(p for p in dataset_dir.iterdir() if (p / "episodes.parquet").exists()):
        index = read_index(split_dir / "episodes.parquet")
        generation = read_generation(split_dir)
        size = sum(f.stat().st_size for f in split_dir.rglob("*") if f.is_file()) / 1e6
        lines.append(
            f"| {split_dir.name} | {len(index)} | {int(index.steps.sum())} | {index.shard.nunique()} | "
            f"{index.door_id.nunique()} | {size:.1f} | `{generation.get('command', '?')}` |"
        )
        splits.append((split_dir.name, index))
    lines += ["", "## Distributions (min / mean / max)", ""]
    columns = [
        "scale",
        "offset_x",
        "offset_y",
        "offset_z",
        "hinge_friction",
        "hinge_stiffness",
        "ee_stiffness",
        "ee_damping",
        "light",
        "perturbation_cycles",
        "radius",
        "final_angle_deg",
        "peak_harmful",
        "mean_harmful",
    ]
    lines.append("| parameter | " + " | ".join(name for name, _ in splits) + " |")
    lines.append("|---" * (len(splits) + 1) + "|")
    for column in columns:
        lines.append(f"| {column} | " + " | ".join(_describe(index[column]) for _, index in splits) + " |")
    lines += [
        "",
        f"Dataset format version {FORMAT_VERSION}. Each split folder holds `shard_*.zarr` (flat per-step arrays",
        "plus `episode_ends`), `episodes.parquet` (one row per episode, every randomised parameter) and",
        "`generation.json`.",
    ]
    return write_text_atomic(dataset_dir / "DATASET.md", "\n".join(lines) + "\n")

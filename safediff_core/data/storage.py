"""Shards: one zarr group per work unit, flat per-step arrays plus ``episode_ends``.

The layout follows Diffusion Policy's ``ReplayBuffer``: every per-tick array has the steps of all the
shard's episodes stacked on axis 0 (chunked per episode), and ``episode_ends[i]`` is one past the last
step of episode ``i``. A shard is written under a temporary name and renamed when complete, so a
folder named ``shard_NNNNN.zarr`` is always whole; its attributes carry the dataset format version,
the fingerprint of the generating config, one metadata record per episode, and a SHA-256 of every
array's values and of the records (``data.schema.array_digest``). Every read checks the arrays it
reads and the records against them: zarr itself would read a flipped byte inside a chunk as other
numbers, and a truncated chunk as bytes from beyond its data.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from safediff_core.data.schema import FORMAT_VERSION, STEP_ARRAYS, Demonstration, array_digest, records_digest
from safediff_core.errors import SafeDiffError
from safediff_core.utils.atomic import atomic_path

EVERY_CHUNK = {"write_empty_chunks": True}
"""zarr leaves out a chunk that holds only the fill value (an episode without perturbation has all-zero
offsets) and reads it back as zeros; storing every chunk is what lets :func:`read_shard` tell a
deleted chunk from an empty one."""


class DatasetError(SafeDiffError):
    """A shard or dataset folder that cannot be used; the message names the file and the problem.

    A :class:`~safediff_core.errors.SafeDiffError`: the CLI reports it in one line with exit status 2.
    """


class CorruptShardError(DatasetError):
    """A shard of the right configuration whose content is incomplete or unreadable: ``generate``
    deletes and re-creates it, everything else refuses it."""


def shard_name(index: int) -> str:
    return f"shard_{index:05d}.zarr"


def write_shard(path: Path, demos: list[Demonstration], records: list[dict], fingerprint: str) -> None:
    """Write ``demos`` as one shard at ``path`` atomically (temporary folder, then rename)."""
    import zarr
    from zarr.codecs import BloscCodec

    lengths = np.array([d.length for d in demos], dtype=np.int64)
    chunk = int(max(1, lengths.max()))
    compressor = BloscCodec(cname="zstd", clevel=3, shuffle="bitshuffle")
    with atomic_path(path) as tmp:
        group = zarr.open_group(str(tmp), mode="w")
        digests = {}
        for name, dtype in STEP_ARRAYS.items():
            data = np.concatenate([getattr(d, name) for d in demos]).astype(dtype)
            group.create_array(
                name, data=data, chunks=(chunk, *data.shape[1:]), compressors=compressor, config=EVERY_CHUNK
            )
            digests[name] = array_digest(data)
        ends = np.cumsum(lengths)
        group.create_array("episode_ends", data=ends, config=EVERY_CHUNK)
        digests["episode_ends"] = array_digest(ends)
        stored = json.loads(json.dumps(records))  # as the attributes will hold them
        group.attrs.update(
            {
                "format_version": FORMAT_VERSION,
                "fingerprint": fingerprint,
                "episodes": stored,
                "array_sha256": digests,
                "records_sha256": records_digest(stored),
            }
        )


def read_shard(path: Path, fingerprint: str | None = None, arrays: tuple[str, ...] | None = None) -> dict:
    """Read and validate a shard; returns ``{"episodes": records, "episode_ends": ..., name: array}``.

    Raises :class:`CorruptShardError` naming the shard when an array or any chunk of one is missing,
    truncated or unreadable (zarr reads a missing chunk as zeros, so presence is checked first), and
    :class:`DatasetError` when it is of another format version or (when ``fingerprint`` is given)
    written by another configuration.
    """
    import zarr

    path = Path(path)
    try:
        group = zarr.open_group(str(path), mode="r")
        attrs = dict(group.attrs)
    except Exception as err:  # noqa: BLE001 - any failure to open means the shard is unusable
        raise CorruptShardError(f"corrupt shard {path}: cannot open it ({err})") from err
    version = attrs.get("format_version")
    if version != FORMAT_VERSION:
        raise DatasetError(
            f"shard {path} has dataset format version {version}, this safediff reads version {FORMAT_VERSION}: "
            f"regenerate it (python -m safediff_core generate --split {path.parent.name} --out {path.parent.parent} "
            "into an empty folder, or delete the old split first)"
        )
    if fingerprint is not None and attrs.get("fingerprint") != fingerprint:
        raise DatasetError(
            f"shard {path} was generated with another configuration (fingerprint {attrs.get('fingerprint')}, "
            f"expected {fingerprint}): delete it or generate into another folder"
        )
    out: dict = {"episodes": attrs.get("episodes", [])}
    digests = attrs.get("array_sha256")
    if not isinstance(digests, dict) or records_digest(out["episodes"]) != attrs.get("records_sha256"):
        raise CorruptShardError(f"corrupt shard {path}: its episode records do not match their checksum")
    try:
        for name in (*STEP_ARRAYS, "episode_ends"):  # every array present, with every chunk of it
            if name not in group:
                raise CorruptShardError(f"corrupt shard {path}: array {name!r} is missing")
            stored = group[name]
            if stored.nchunks_initialized != stored.nchunks:
                missing = stored.nchunks - stored.nchunks_initialized
                raise CorruptShardError(
                    f"corrupt shard {path}: array {name!r} lacks {missing} of its {stored.nchunks} chunks "
                    "(a missing chunk would read as zeros)"
                )
        ends = _verified(path, group, "episode_ends", digests)
        out["episode_ends"] = ends
        for name in arrays if arrays is not None else tuple(STEP_ARRAYS):
            if name == "episode_ends":
                continue
            data = _verified(path, group, name, digests)
            if len(data) != (int(ends[-1]) if len(ends) else 0):
                raise CorruptShardError(
                    f"corrupt shard {path}: array {name!r} has {len(data)} steps, expected {ends[-1]}"
                )
            out[name] = data
    except DatasetError:
        raise
    except Exception as err:  # noqa: BLE001 - truncated chunks surface as codec or key errors
        raise CorruptShardError(f"corrupt shard {path}: {type(err).__name__}: {err}") from err
    if len(out["episodes"]) != len(ends):
        raise CorruptShardError(f"corrupt shard {path}: {len(ends)} episodes stored but {len(out['episodes'])} records")
    return out


def _verified(path: Path, group, name: str, digests: dict) -> np.ndarray:
    """Array ``name`` of an open shard, refused unless its values match the digest written with it."""
    try:
        data = np.asarray(group[name][:])
    except Exception as err:  # noqa: BLE001 - a damaged chunk surfaces as a codec, shape or key error
        raise CorruptShardError(
            f"corrupt shard {path}: array {name!r} cannot be read ({type(err).__name__}: {err})"
        ) from err
    if array_digest(data) != digests.get(name):
        raise CorruptShardError(
            f"corrupt shard {path}: array {name!r} does not match its checksum "
            "(a damaged, truncated or rewritten chunk)"
        )
    return data


def verify_shard(path: Path, fingerprint: str | None = None) -> dict:
    """Read every array of a shard, each checked against its checksum (``generate``'s completeness scan)."""
    return read_shard(path, fingerprint, arrays=(*STEP_ARRAYS, "episode_ends"))


def shard_digest(path: Path) -> str:
    """The checksums a shard recorded of its arrays and records, combined (no array is read): what a
    resumed training compares to know that its data did not change."""
    import zarr

    attrs = dict(zarr.open_group(str(path), mode="r").attrs)
    return records_digest([attrs.get("array_sha256"), attrs.get("records_sha256")])


def read_episode_arrays(split_dir: Path, name: str, episodes: int) -> list[np.ndarray]:
    """One per-step array (``name`` of :data:`STEP_ARRAYS`) of the first ``episodes`` episodes of a
    split, its shards in order, each episode's steps apart."""
    shards = sorted(Path(split_dir).glob("shard_*.zarr"))
    if not shards:
        raise DatasetError(
            f"{split_dir} holds no shards: generate the split first (python -m safediff_core generate ...)"
        )
    out: list[np.ndarray] = []
    for path in shards:
        shard = read_shard(path, arrays=(name,))
        ends = shard["episode_ends"].astype(int)
        for start, end in zip(np.concatenate([[0], ends[:-1]]), ends, strict=True):
            out.append(np.asarray(shard[name][start:end]))
            if len(out) == episodes:
                return out
    return out

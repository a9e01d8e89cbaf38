"""Bring your own recordings: the episode schema a real robot's log must follow, and its importer.

A **recording folder** holds ``recording.json`` and one ``episode_NNNNN.npz`` per demonstration.
Every array is sampled at the policy rate (10 Hz), one row per control tick ``i``, taken *before*
the tick's action is executed. Frames: the robot's base frame (metres, z up, the door in front
along +x); quaternions ``x y z w``.

=================  ==================  ======  ===========================================================
array              shape               unit    meaning
=================  ==================  ======  ===========================================================
``image``          (T, H, W, 3) uint8  -       RGB frame of the fixed camera (H = W = the model's, 64)
``ee_pose``        (T, 7)              m, -    tool point position + orientation (the point that holds the handle)
``ee_twist``       (T, 6)              m/s     tool linear velocity (3) and angular velocity (3, rad/s)
``joint_pos``      (T, 7)              rad     iiwa14 joint positions
``joint_vel``      (T, 7)              rad/s   iiwa14 joint velocities
``force``          (T, 3)              N       newest force reading at tick i (force *on the handle*, base
                                               frame): the reading taken at the end of tick i-1. Row 0 is
                                               the reading before any motion (our simulator logs zero)
``label``          (T, L, 7) optional  m, -    the L safe tool poses after tick i; when absent, the next L
                                               recorded ``ee_pose`` rows (the last one repeated), which is
                                               right for a careful, safe demonstration
``action``         (T, 7) optional     m, -    the commanded target of tick i (default: ``label[:, 0]``)
``door_angle``     (T,) optional       rad     hinge angle from an encoder or motion capture (default NaN)
``harmful_force``  (T,) optional       N       harmful force after the tick, if known (default NaN)
=================  ==================  ======  ===========================================================

``recording.json``: ``{"schema": 1, "control_hz": 10, "door": "<name>", "seen": true, "label_horizon": L}``
(``label_horizon`` must match the model's, 16 by default). The force history a planner sees at
tick ``i`` is built from the ``force`` column exactly as the simulator builds it: the last K rows up
to and including row ``i``, zeros before row 0.

The importer checks every file (shapes, dtypes, finite forces and poses, unit quaternions) and names
the file and the problem when one is wrong; shards are written atomically, so an interrupted import
leaves no half shard. :func:`export_recordings` writes the same format from a generated split: the
real-proxy domain's episodes exported and re-imported give identical training windows (a test).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safediff_core.data.schema import Demonstration
from safediff_core.data.storage import DatasetError, read_shard, shard_name, write_shard
from safediff_core.sim.randomization import EpisodeParams
from safediff_core.utils.atomic import atomic_path, remove_stale_temporaries, write_json_atomic
from safediff_core.utils.inputs import safe_name

SCHEMA_VERSION = 1
REQUIRED = {"image": 4, "ee_pose": 2, "ee_twist": 2, "joint_pos": 2, "joint_vel": 2, "force": 2}
"""Required arrays and their number of dimensions."""
WIDTHS = {"ee_pose": 7, "ee_twist": 6, "joint_pos": 7, "joint_vel": 7, "force": 3}


@dataclass(frozen=True)
class ImportReport:
    episodes: int
    steps: int
    shards: int
    split_dir: Path


def force_histories(force: np.ndarray, k: int) -> np.ndarray:
    """(T, K, 3): at tick ``i`` the last ``k`` rows of ``force`` up to row ``i``, zero-padded before row 0."""
    padded = np.concatenate([np.zeros((k - 1, 3), dtype=force.dtype), force])
    return np.stack([padded[i : i + k] for i in range(len(force))])


def labels_from_poses(ee_pose: np.ndarray, horizon: int) -> np.ndarray:
    """(T, L, 7): the next ``horizon`` recorded poses after each tick, the last pose repeated at the end."""
    padded = np.concatenate([ee_pose[1:], np.repeat(ee_pose[-1:], horizon, axis=0)])
    return np.stack([padded[i : i + horizon] for i in range(len(ee_pose))])


def _continuous_quaternions(poses: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Flip quaternions (last axis 3:7) onto the hemisphere of ``reference``, as the simulator does."""
    out = poses.copy()
    flip = (out[..., 3:7] @ reference) < 0
    out[..., 3:7][flip] *= -1
    return out


def _check(name: str, array: np.ndarray, where: Path, steps: int | None, finite: bool = True) -> None:
    if array.ndim != REQUIRED.get(name, array.ndim):
        raise DatasetError(f"{where}: {name!r} has shape {array.shape}, expected {REQUIRED[name]} dimensions")
    if name in WIDTHS and array.shape[-1] != WIDTHS[name]:
        raise DatasetError(f"{where}: {name!r} has shape {array.shape}, expected (T, {WIDTHS[name]})")
    if steps is not None and len(array) != steps:
        raise DatasetError(f"{where}: {name!r} has {len(array)} rows, 'image' has {steps}")
    if not np.issubdtype(array.dtype, np.number) or np.issubdtype(array.dtype, np.complexfloating):
        raise DatasetError(f"{where}: {name!r} has dtype {array.dtype}, expected real numbers")
    if finite and name != "image" and not np.all(np.isfinite(array)):
        row = int(np.argwhere(~np.isfinite(array))[0][0])
        raise DatasetError(f"{where}: {name!r} holds NaN or infinite values (first at row {row})")


def _check_quaternions(name: str, poses: np.ndarray, where: Path) -> None:
    """Poses (..., 7) must carry unit quaternions in 3:7 (1e-3 of slack for float32 logs)."""
    norms = np.linalg.norm(poses[..., 3:7], axis=-1)
    if np.abs(norms - 1.0).max() > 1e-3:
        raise DatasetError(
            f"{where}: {name!r} quaternions must be unit length (norms {norms.min():.3f}..{norms.max():.3f})"
        )


def _check_optional(arrays: dict[str, np.ndarray], where: Path, steps: int, horizon: int) -> None:
    """The optional arrays, when present, as strictly as the required ones: one bad row in
    ``door_angle`` would otherwise shift every later episode's angles in the shard."""
    shapes = {"label": (steps, horizon, 7), "action": (steps, 7), "door_angle": (steps,), "harmful_force": (steps,)}
    for name, shape in shapes.items():
        if name not in arrays:
            continue
        if arrays[name].shape != shape:
            raise DatasetError(f"{where}: {name!r} has shape {arrays[name].shape}, expected {shape}")
        # NaN marks an unknown reading in the two scalar logs (the schema's default); never in a pose.
        _check(name, arrays[name], where, steps, finite=name in ("label", "action"))
        if name in ("label", "action"):
            _check_quaternions(name, arrays[name], where)
    if "harmful_force" in arrays and (arrays["harmful_force"] < 0).any():
        raise DatasetError(f"{where}: 'harmful_force' is a magnitude and cannot be negative")


def read_recording(path: Path, horizon: int, force_history: int, image_size: int) -> Demonstration:
    """One ``episode_*.npz`` as a :class:`Demonstration`, validated (errors name the file)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as err:  # noqa: BLE001 - any failure to read means the file is unusable
        raise DatasetError(f"{path}: not a readable .npz recording ({err})") from err
    missing = sorted(set(REQUIRED) - set(arrays))
    if missing:
        raise DatasetError(f"{path}: missing array(s) {missing}; the schema is in safediff_core/data/recordings.py")
    image = arrays["image"]
    _check("image", image, path, None)
    if image.dtype != np.uint8 or image.shape[1:] != (image_size, image_size, 3):
        raise DatasetError(
            f"{path}: 'image' must be uint8 (T, {image_size}, {image_size}, 3), got {image.dtype} {image.shape}"
        )
    steps = len(image)
    if steps < 2:
        raise DatasetError(f"{path}: an episode needs at least 2 ticks, got {steps}")
    for name in ("ee_pose", "ee_twist", "joint_pos", "joint_vel", "force"):
        _check(name, arrays[name], path, steps)
    _check_quaternions("ee_pose", arrays["ee_pose"], path)
    _check_optional(arrays, path, steps, horizon)
    reference = arrays["ee_pose"][0, 3:7].astype(np.float64)
    pose = _continuous_quaternions(arrays["ee_pose"].astype(np.float32), reference)
    if "label" in arrays:
        label = _continuous_quaternions(arrays["label"].astype(np.float32), reference)
    else:
        label = labels_from_poses(pose, horizon)
    action = arrays.get("action", label[:, 0]).astype(np.float32)
    nan = np.full(steps, np.nan, dtype=np.float32)
    states = np.concatenate([pose, arrays["ee_twist"], arrays["joint_pos"], arrays["joint_vel"]], axis=1)
    harmful = arrays.get("harmful_force", nan).astype(np.float32)
    return Demonstration(
        params=_unknown_params(),
        images=image,
        states=states.astype(np.float32),
        force_histories=force_histories(arrays["force"].astype(np.float32), force_history),
        door_angles=arrays.get("door_angle", nan).astype(np.float32),
        labels=label,
        actions=action,
        offsets=np.zeros((steps, 3), dtype=np.float32),
        harmful=harmful,
        effective=nan.copy(),
        meta={"final_angle_deg": float(np.degrees(arrays["door_angle"][-1])) if "door_angle" in arrays else np.nan},
    )


def _unknown_params() -> EpisodeParams:
    """A real episode's randomisation is unknown: NaN, and no perturbation cycles."""
    nan = float("nan")
    return EpisodeParams(-1, nan, (nan, nan, nan), nan, nan, nan, nan, nan, (), (), (), ())


def import_recordings(
    recordings_dir: Path,
    dataset_dir: Path,
    split: str = "proxy_train",
    *,
    episodes_per_shard: int = 16,
    force_history: int = 8,
    image_size: int = 64,
) -> ImportReport:
    """Import a recording folder as ``split`` of ``dataset_dir`` (shards + ``episodes.parquet``)."""
    from safediff_core.data.index import build_index

    safe_name(split, "--split")  # it becomes a folder: never a path that leaves dataset_dir
    remove_stale_temporaries(Path(dataset_dir) / split)  # what an import killed mid-way left behind
    recordings_dir = Path(recordings_dir)
    meta_path = recordings_dir / "recording.json"
    if not meta_path.exists():
        raise DatasetError(f"{recordings_dir}: no recording.json (see the schema in safediff_core/data/recordings.py)")
    meta = read_recording_meta(meta_path)
    horizon = meta["label_horizon"]
    files = sorted(recordings_dir.glob("episode_*.npz"))
    if not files:
        raise DatasetError(f"{recordings_dir}: no episode_*.npz files")
    split_dir = Path(dataset_dir) / split
    if split_dir.exists() and not split_dir.is_dir():
        raise DatasetError(f"{split_dir} is a file, not a split folder: choose another --out or --split")
    if split_dir.exists() and any(split_dir.iterdir()):
        raise DatasetError(f"{split_dir} is not empty: import into a new or empty split folder")
    fingerprint = "import-" + hashlib.sha1(meta_path.read_bytes()).hexdigest()[:12]
    steps, shards = 0, 0
    # All or nothing: the shards go into a temporary split folder renamed into place at the end, so a
    # bad 19th file of 20 leaves nothing behind and the corrected folder imports at once.
    with atomic_path(split_dir) as tmp_dir:
        tmp_dir.mkdir(parents=True)
        for shard, start in enumerate(range(0, len(files), episodes_per_shard)):
            demos, records = [], []
            for index, path in enumerate(files[start : start + episodes_per_shard], start=start):
                demo = read_recording(path, horizon, force_history, image_size)
                demos.append(demo)
                records.append(_import_record(index, path, demo, split, shard, meta))
                steps += demo.length
            write_shard(tmp_dir / shard_name(shard), demos, records, fingerprint)
            shards += 1
        build_index(tmp_dir, fingerprint)
        write_json_atomic(tmp_dir / "generation.json", {"split": split, "imported_from": str(recordings_dir), **meta})
        if split_dir.exists():
            split_dir.rmdir()  # empty (checked above): the rename needs the name free
    return ImportReport(episodes=len(files), steps=steps, shards=shards, split_dir=split_dir)


META_FIELDS = {"schema": int, "control_hz": (int, float), "door": str, "seen": bool, "label_horizon": int}
"""Fields of ``recording.json`` and their JSON types (every field but ``schema`` is optional)."""


def read_recording_meta(meta_path: Path) -> dict:
    """``recording.json``, validated field by field (errors name the file and the field), with the
    defaults filled in: ``control_hz`` 10, ``door`` "unknown", ``seen`` true, ``label_horizon`` 16."""
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DatasetError(f"{meta_path}: not readable JSON ({err})") from None
    if not isinstance(meta, dict):
        raise DatasetError(f"{meta_path}: expected a JSON object, got {type(meta).__name__}")
    for name, kind in META_FIELDS.items():
        value = meta.get(name)
        # bool is an int in Python: a ``true`` horizon or rate is refused as well
        if value is not None and (not isinstance(value, kind) or (kind is not bool and isinstance(value, bool))):
            raise DatasetError(f"{meta_path}: {name!r} is {value!r}, expected a JSON {_json_kind(kind)}")
    if meta.get("schema") != SCHEMA_VERSION:
        raise DatasetError(f"{meta_path}: schema {meta.get('schema')}, this safediff reads schema {SCHEMA_VERSION}")
    meta = {"control_hz": 10, "door": "unknown", "seen": True, "label_horizon": 16, **meta}
    if meta["control_hz"] != 10:
        raise DatasetError(f"{meta_path}: control_hz {meta['control_hz']}, the models plan at 10 Hz: resample first")
    if meta["label_horizon"] < 1:
        raise DatasetError(f"{meta_path}: label_horizon must be >= 1, got {meta['label_horizon']}")
    return meta


def _json_kind(kind) -> str:
    return {int: "integer", str: "string", bool: "boolean"}.get(kind, "number")


def _import_record(index: int, path: Path, demo: Demonstration, split: str, shard: int, meta: dict) -> dict:
    # Unknown quantities are None, not NaN: shard attributes are strict JSON.
    final_angle = float(demo.meta["final_angle_deg"]) if np.isfinite(demo.meta["final_angle_deg"]) else None
    peak = float(np.nanmax(demo.harmful)) if np.isfinite(demo.harmful).any() else None
    return {
        "index": index,
        "seed": -1,
        "split": split,
        "seen": bool(meta.get("seen", True)),
        "shard": shard,
        "steps": demo.length,
        "final_angle_deg": final_angle,
        "door": str(meta.get("door", "unknown")),
        "source": path.name,
        "peak_harmful": peak,
        "params": {},
    }


def export_recordings(dataset_dir: Path, split: str, out_dir: Path, door: str = "", seen: bool = True) -> int:
    """Write ``split`` of a generated dataset in the recording schema (what a real robot's logger would
    write); returns the number of episodes. Episodes keep their scenario index in the file name."""
    from safediff_core.data.index import load_index

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    index = load_index(dataset_dir, split)
    horizon = None
    count = 0
    for shard_id in sorted(index["shard"].unique()):
        shard = read_shard(Path(dataset_dir) / split / shard_name(int(shard_id)))
        starts = np.concatenate([[0], shard["episode_ends"][:-1]])
        for record, start, end in zip(shard["episodes"], starts, shard["episode_ends"], strict=True):
            states = shard["states"][start:end]
            labels = shard["labels"][start:end]
            horizon = labels.shape[1]
            arrays = {
                "image": shard["images"][start:end],
                "ee_pose": states[:, :7],
                "ee_twist": states[:, 7:13],
                "joint_pos": states[:, 13:20],
                "joint_vel": states[:, 20:27],
                "force": shard["force_histories"][start:end, -1],
                "label": labels,
                "action": shard["actions"][start:end],
                "door_angle": shard["door_angles"][start:end],
                "harmful_force": shard["harmful"][start:end],
            }
            with atomic_path(out_dir / f"episode_{record['index']:05d}.npz") as tmp:
                np.savez_compressed(tmp, **arrays)
            count += 1
    write_json_atomic(
        out_dir / "recording.json",
        {"schema": SCHEMA_VERSION, "control_hz": 10, "door": door, "seen": seen, "label_horizon": horizon},
    )
    return count

"""Bring-your-own-recordings: the schema round trip and clear errors for bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from safediff_core.cli import main
from safediff_core.data.generate import GenerateConfig, generate
from safediff_core.data.recordings import export_recordings, force_histories, import_recordings, labels_from_poses
from safediff_core.data.storage import DatasetError
from safediff_core.data.windows import WindowDataset


@pytest.fixture(scope="module")
def proxy_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("proxy")
    generate(
        GenerateConfig(split="proxy_train", out=out, profile="smoke", episodes=3, episodes_per_shard=2), progress=False
    )
    return out


def test_proxy_episodes_round_trip_to_identical_windows(proxy_dataset, tmp_path):
    count = export_recordings(proxy_dataset, "proxy_train", tmp_path / "rec", door="door_57", seen=True)
    assert count == 3 and len(list((tmp_path / "rec").glob("episode_*.npz"))) == 3
    assert main(["import", "--recordings", str(tmp_path / "rec"), "--out", str(tmp_path / "imported")]) == 0
    original = WindowDataset(proxy_dataset, "proxy_train")
    imported = WindowDataset(tmp_path / "imported", "proxy_train")
    a, b = original.tensors(), imported.tensors()
    assert set(a) == set(b)
    for key in a:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key
    assert original.normalizer == imported.normalizer


def test_derived_history_and_labels():
    force = np.arange(12, dtype=np.float32).reshape(4, 3)
    history = force_histories(force, 3)
    assert history.shape == (4, 3, 3)
    assert np.array_equal(history[0], [[0, 0, 0], [0, 0, 0], [0, 1, 2]])
    assert np.array_equal(history[3], force[1:4])
    poses = np.arange(5, dtype=np.float32)[:, None].repeat(7, axis=1)
    labels = labels_from_poses(poses, 3)
    assert labels[:, :, 0].tolist() == [[1, 2, 3], [2, 3, 4], [3, 4, 4], [4, 4, 4], [4, 4, 4]]


def _write(folder, **arrays):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "recording.json").write_text(json.dumps({"schema": 1, "control_hz": 10, "label_horizon": 16}))
    np.savez(folder / "episode_00000.npz", **arrays)


def _good(steps=5):
    pose = np.zeros((steps, 7), dtype=np.float32)
    pose[:, 6] = 1.0
    return {
        "image": np.zeros((steps, 64, 64, 3), dtype=np.uint8),
        "ee_pose": pose,
        "ee_twist": np.zeros((steps, 6)),
        "joint_pos": np.zeros((steps, 7)),
        "joint_vel": np.zeros((steps, 7)),
        "force": np.zeros((steps, 3)),
    }


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"force": np.full((5, 3), np.nan)}, "'force' holds NaN"),
        ({"ee_twist": np.zeros((5, 5))}, r"'ee_twist' has shape \(5, 5\)"),
        ({"joint_pos": np.zeros((4, 7))}, "'joint_pos' has 4 rows"),
        ({"image": np.zeros((5, 32, 32, 3), dtype=np.uint8)}, "'image' must be uint8"),
        ({"ee_pose": np.zeros((5, 7))}, "unit length"),
        ({"door_angle": np.zeros(2)}, r"'door_angle' has shape \(2,\), expected \(5,\)"),
        ({"label": np.full((5, 16, 7), 3.0 / 2.0)}, "'label' quaternions must be unit length"),
        ({"action": np.full((5, 7), np.nan)}, "'action' holds NaN"),
        ({"harmful_force": -np.ones(5)}, "cannot be negative"),
        ({"ee_twist": np.zeros((5, 6), dtype=complex)}, "'ee_twist' has dtype complex128, expected real numbers"),
    ],
)
def test_bad_recordings_are_named(tmp_path, change, message):
    _write(tmp_path / "rec", **{**_good(), **change})
    with pytest.raises(DatasetError, match=message):
        import_recordings(tmp_path / "rec", tmp_path / "out")


def test_a_minimal_recording_imports_and_labels_come_from_poses(tmp_path):
    _write(tmp_path / "rec", **_good())
    report = import_recordings(tmp_path / "rec", tmp_path / "out")
    assert report.episodes == 1 and report.steps == 5
    windows = WindowDataset(tmp_path / "out", "proxy_train")
    assert len(windows) == 5
    with pytest.raises(DatasetError, match="is not empty"):
        import_recordings(tmp_path / "rec", tmp_path / "out")
    missing = _good()
    del missing["force"]
    _write(tmp_path / "rec2", **missing)
    assert main(["import", "--recordings", str(tmp_path / "rec2"), "--out", str(tmp_path / "out2")]) == 2


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ({"schema": 1, "label_horizon": "16"}, "'label_horizon' is '16', expected a JSON integer"),
        ({"schema": 1, "control_hz": [10]}, r"'control_hz' is \[10\], expected a JSON number"),
        ({"schema": 1, "seen": "yes"}, "'seen' is 'yes', expected a JSON boolean"),
        ({"schema": 1, "label_horizon": 0}, "label_horizon must be >= 1"),
        ("not json", "not readable JSON"),
    ],
)
def test_bad_recording_json_is_named(tmp_path, meta, message):
    _write(tmp_path / "rec", **_good())
    (tmp_path / "rec" / "recording.json").write_text(meta if isinstance(meta, str) else json.dumps(meta))
    with pytest.raises(DatasetError, match=message) as err:
        import_recordings(tmp_path / "rec", tmp_path / "out")
    assert "recording.json" in str(err.value)


def test_import_is_all_or_nothing(tmp_path):
    """A bad last file leaves no split behind, and the corrected folder then imports."""
    _write(tmp_path / "rec", **_good())
    for i in range(1, 3):
        np.savez(tmp_path / "rec" / f"episode_{i:05d}.npz", **_good())
    np.savez(tmp_path / "rec" / "episode_00003.npz", **{**_good(), "door_angle": np.zeros(2)})
    with pytest.raises(DatasetError, match="episode_00003"):
        import_recordings(tmp_path / "rec", tmp_path / "out", episodes_per_shard=1)
    assert not (tmp_path / "out" / "proxy_train").exists()
    assert not any(p.name.startswith(".") for p in (tmp_path / "out").iterdir())
    np.savez(tmp_path / "rec" / "episode_00003.npz", **_good())
    assert import_recordings(tmp_path / "rec", tmp_path / "out", episodes_per_shard=1).episodes == 4


def test_a_label_horizon_other_than_the_models_is_named_at_training(tmp_path):
    from safediff_core.training import TrainConfig, TrainingData, train_planner

    _write(tmp_path / "rec", **_good())
    for i in range(1, 3):
        np.savez(tmp_path / "rec" / f"episode_{i:05d}.npz", **_good())
    (tmp_path / "rec" / "recording.json").write_text(json.dumps({"schema": 1, "label_horizon": 8}))
    import_recordings(tmp_path / "rec", tmp_path / "out")
    with pytest.raises(DatasetError, match="labels hold 8 states, the safediff model plans 16"):
        train_planner(
            TrainingData(tmp_path / "out", "proxy_train"),
            tmp_path / "run",
            train_config=TrainConfig(epochs=1, rollout_episodes=0),
            progress=False,
        )


def test_a_robots_recording_is_imported_read_and_windowed_without_the_simulator(tmp_path):
    """The data layer sits below the simulator: importing a recording, reading its shard and building
    training windows never loads PyBullet (a fresh interpreter, so no other test's import counts)."""
    import subprocess
    import sys

    _write(tmp_path / "rec", **_good())
    script = f"""
import sys
from pathlib import Path
from safediff_core.data.recordings import import_recordings
from safediff_core.data.storage import read_shard
from safediff_core.data.windows import WindowDataset
out = Path({str(tmp_path / "out")!r})
import_recordings(Path({str(tmp_path / "rec")!r}), out)
assert read_shard(next((out / "proxy_train").glob("shard_*.zarr")))["episode_ends"][-1] == 5
assert len(WindowDataset(out, "proxy_train")) == 5
loaded = [m for m in ("pybullet", "safediff_core.sim.env", "safediff_core.policies") if m in sys.modules]
assert not loaded, loaded
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr

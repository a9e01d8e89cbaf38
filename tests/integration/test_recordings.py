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
    with pytest.raises(DatasetError, match="already holds shards"):
        import_recordings(tmp_path / "rec", tmp_path / "out")
    missing = _good()
    del missing["force"]
    _write(tmp_path / "rec2", **missing)
    assert main(["import", "--recordings", str(tmp_path / "rec2"), "--out", str(tmp_path / "out2")]) == 2

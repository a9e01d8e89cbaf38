"""Dataset generation: determinism, resumption after a crash, corruption handling, Dask, windows."""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from safediff_core.data.generate import GenerateConfig, generate
from safediff_core.data.index import dataset_digest, load_index
from safediff_core.data.storage import DatasetError, read_shard
from safediff_core.data.windows import WindowDataset, split_episodes
from safediff_core.models.normalizer import Normalizer
from safediff_core.utils.atomic import write_json_atomic

SMALL = {"split": "train", "profile": "smoke", "episodes": 8, "episodes_per_shard": 2}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """8 training episodes in 4 shards, generated once by one worker."""
    out = tmp_path_factory.mktemp("reference")
    generate(GenerateConfig(out=out, workers=1, **SMALL), progress=False)
    return out


def test_same_seed_gives_identical_data_with_one_or_two_workers(reference, tmp_path):
    generate(GenerateConfig(out=tmp_path, workers=2, **SMALL), progress=False)
    assert dataset_digest(tmp_path / "train") == dataset_digest(reference / "train")


def test_index_card_and_records(reference):
    index = load_index(reference, "train")
    assert sorted(index["index"]) == list(range(8)) and index["shard"].nunique() == 4
    assert {
        "door_id",
        "scale",
        "hinge_friction",
        "ee_stiffness",
        "light",
        "perturbation_cycles",
        "success",
        "peak_harmful",
        "peak_effective",
    } <= set(index.columns)
    assert index["seen"].all()
    card = (reference / "DATASET.md").read_text()
    assert "| train | 8 |" in card and "python -m safediff_core generate" in card


def test_forces_carry_the_state_error(reference):
    shard = read_shard(reference / "train" / "shard_00000.zarr")
    error = np.linalg.norm(shard["offsets"], axis=1)
    perturbed = error > 0.002
    correlation = np.corrcoef(error[perturbed], shard["harmful"][perturbed])[0, 1]
    assert correlation > 0.9
    assert shard["labels"].shape[1:] == (16, 7) and shard["images"].dtype == np.uint8


def test_resume_after_sigkill_gives_the_uninterrupted_dataset(reference, tmp_path):
    command = [
        sys.executable,
        "-m",
        "safediff_core",
        "generate",
        "--profile",
        "smoke",
        "--split",
        "train",
        "--out",
        str(tmp_path),
        "--episodes",
        "8",
        "--episodes-per-shard",
        "2",
        "--workers",
        "2",
    ]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list((tmp_path / "train").glob("shard_*.zarr")):
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    complete = list((tmp_path / "train").glob("shard_*.zarr"))
    assert 1 <= len(complete) < 4, "the kill should land mid-way"
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "already complete" in result.stdout
    assert dataset_digest(tmp_path / "train") == dataset_digest(reference / "train")
    assert sorted(load_index(tmp_path, "train")["index"]) == list(range(8))
    assert not list((tmp_path / "train").glob(".shard_*")), "temporary shards are cleaned up"


def _assert_generate_redoes_one_shard(copy: Path, reference: Path, untouched: str) -> None:
    """A rerun of ``generate`` re-creates exactly one (the damaged) shard, leaves ``untouched`` as it
    was, and the dataset then equals the clean one bit for bit."""
    before = (copy / "train" / untouched).stat().st_mtime_ns
    report = generate(GenerateConfig(out=copy, workers=1, **SMALL), progress=False)
    assert report.generated_shards == 1
    assert (copy / "train" / untouched).stat().st_mtime_ns == before
    assert dataset_digest(copy / "train") == dataset_digest(reference / "train")


def test_corrupt_and_truncated_shards_are_named(reference, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    shard = copy / "train" / "shard_00001.zarr"
    chunk = next(p for p in (shard / "states").rglob("*") if p.is_file() and p.name != "zarr.json")
    chunk.write_bytes(chunk.read_bytes()[:10])
    with pytest.raises(DatasetError, match=r"corrupt shard .*shard_00001\.zarr"):
        read_shard(shard)
    shutil.rmtree(copy / "train" / "shard_00002.zarr" / "labels")
    with pytest.raises(DatasetError, match=r"shard_00002\.zarr: array 'labels' is missing"):
        read_shard(copy / "train" / "shard_00002.zarr")


def test_a_missing_chunk_is_named_and_generate_recreates_only_that_shard(reference, tmp_path):
    """zarr reads a missing chunk as zeros: the shard must be refused, and ``generate`` must redo it."""
    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    shard = copy / "train" / "shard_00002.zarr"
    chunk = next(p for p in (shard / "labels").rglob("*") if p.is_file() and p.name != "zarr.json")
    chunk.unlink()
    with pytest.raises(DatasetError, match=r"shard_00002\.zarr: array 'labels' lacks 1 of its"):
        read_shard(shard)
    _assert_generate_redoes_one_shard(copy, reference, untouched="shard_00001.zarr")


def test_shard_from_another_config_is_refused(reference, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    with pytest.raises(DatasetError, match="another configuration"):
        generate(GenerateConfig(out=copy, workers=1, seed=1, **SMALL), progress=False)


def test_dask_local_cluster_gives_the_same_dataset(reference, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        generate(GenerateConfig(out=tmp_path, scheduler=cluster.scheduler_address, **SMALL), progress=False)
    assert dataset_digest(tmp_path / "train") == dataset_digest(reference / "train")


def test_window_dataset_and_normaliser(reference, tmp_path):
    index = load_index(reference, "train")
    train_ids, val_ids = split_episodes(index, val_fraction=0.25, seed=0)
    assert len(val_ids) == 2 and not set(train_ids) & set(val_ids)
    train = WindowDataset(reference, "train", train_ids)
    val = WindowDataset(reference, "train", val_ids, normalizer=train.normalizer)
    assert set(train.episode) == set(train_ids) and set(val.episode) == set(val_ids)
    item = train[0]
    assert item["image"].shape == (3, 64, 64) and item["state"].shape == (27,)
    assert item["force_history"].shape == (8, 3) and item["label"].shape == (16, 7)
    states = np.stack([train.normalizer.normalize_state(s) for s in train.states])
    assert states.min() >= -1.0 - 1e-5 and states.max() <= 1.0 + 1e-5
    n = train.normalizer
    restored = n.unnormalize_label(n.normalize_label(train.labels[:5], train.states[:5]), train.states[:5])
    assert np.allclose(restored, train.labels[:5], atol=1e-5)
    labels = np.stack([n.normalize_label(lab, s) for lab, s in zip(train.labels, train.states, strict=True)])
    assert labels.min() >= -1.0 - 1e-5 and labels.max() <= 1.0 + 1e-5
    span = np.asarray(n.label_max)[:, :3] - np.asarray(n.label_min)[:, :3]  # (L, 3), per planned step
    assert n.label_frame == "tool" and span.max() < 0.4, "tool-frame offsets are centimetres"
    relative = Normalizer.fit(train.states, train.labels, train.force_histories, label_frame="tool_pose")
    assert np.allclose(
        np.abs(relative.unnormalize_label(relative.normalize_label(train.labels, train.states), train.states)),
        np.abs(train.labels),
        atol=1e-5,
    ), "the tool_pose frame decodes what it encodes (up to a quaternion's sign)"
    turn = np.asarray(relative.label_max)[0, 3:6] - np.asarray(relative.label_min)[0, 3:6]
    assert turn.max() < 0.3, "relative to the tool, the first orientation is a turn of degrees"
    assert span[0].max() < span[-1].max() / 3, "the first planned step varies far less than the last"
    write_json_atomic(tmp_path / "normalizer.json", dataclasses.asdict(train.normalizer))  # as checkpoints store it
    assert Normalizer.load(tmp_path / "normalizer.json") == train.normalizer


def test_generate_cli_refuses_bad_input(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "safediff_core", "generate", "--split", "attic", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and "unknown split 'attic'" in result.stderr


def test_a_second_generate_on_a_busy_split_stops_in_one_line(tmp_path):
    """Two writers of one split would interleave (and the second would delete the first's temporary
    shards): the second gets one line and exit 2, and writes nothing."""
    import socket

    from safediff_core.utils.locks import LOCK_NAME

    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / "train").mkdir()
        (tmp_path / "train" / LOCK_NAME).write_text(f"{socket.gethostname()} {holder.pid}")
        command = [sys.executable, "-m", "safediff_core", "generate", "--profile", "smoke", "--split", "train"]
        result = subprocess.run([*command, "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    finally:
        holder.kill()
        holder.wait()
    assert result.returncode == 2, result.stderr
    ours = [line for line in result.stderr.splitlines() if not line.startswith("pybullet build time")]
    assert len(ours) == 1 and f"in use by process {holder.pid}" in ours[0]
    assert sorted(p.name for p in (tmp_path / "train").iterdir()) == [LOCK_NAME]


def test_a_preview_is_the_first_shards_of_the_dataset_that_a_later_generation_completes(tmp_path):
    from safediff_core.data.generate import default_dataset_dir, ensure_dataset
    from safediff_core.errors import ConfigError

    out = ensure_dataset(tmp_path, "smoke", episodes=16, progress=False)
    assert out == default_dataset_dir(tmp_path, "smoke")
    assert len(load_index(out, "train")) == 16
    first = sorted((out / "train").glob("shard_*"))
    kept = {p.name: p.stat().st_mtime_ns for p in first}
    ensure_dataset(tmp_path, "smoke", progress=False)  # the whole split: the preview's shards are kept
    whole = load_index(out, "train")
    assert len(whole) == GenerateConfig(split="train", out=out, profile="smoke").n_episodes > 16
    assert {p.name: p.stat().st_mtime_ns for p in first} == kept
    ensure_dataset(tmp_path, "smoke", episodes=16, progress=False)  # a preview of a whole split: nothing to do
    assert len(load_index(out, "train")) == len(whole)
    with pytest.raises(ConfigError, match="whole shards"):
        ensure_dataset(tmp_path, "smoke", episodes=10, progress=False)


ARRAY_NAMES = ("images", "states", "force_histories", "door_angles", "labels", "actions", "offsets", "harmful",
               "effective", "episode_ends")  # fmt: skip


def _chunk_of(shard: Path, name: str) -> Path:
    return next(p for p in sorted((shard / name).rglob("*")) if p.is_file() and p.name != "zarr.json")


@pytest.mark.parametrize("damage", ["flip", "truncate"])
@pytest.mark.parametrize("name", ARRAY_NAMES)
def test_a_damaged_chunk_of_any_array_is_refused_by_name_and_regenerated(reference, tmp_path, name, damage):
    """zarr alone reads a flipped byte inside a compressed chunk as other numbers and a truncated chunk
    as bytes from beyond its data; the recorded checksums refuse both, and ``generate`` redoes exactly
    the damaged shard, after which the dataset equals the clean one bit for bit."""
    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    shard = copy / "train" / "shard_00001.zarr"
    chunk = _chunk_of(shard, name)
    data = bytearray(chunk.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0x10
    else:
        data = data[: len(data) // 2]
    chunk.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=rf"shard_00001\.zarr: .*{name}"):
        read_shard(shard, arrays=(name,) if name != "episode_ends" else ())
    _assert_generate_redoes_one_shard(copy, reference, untouched="shard_00002.zarr")


def test_an_older_shard_format_is_refused_naming_its_version_and_the_command(reference, tmp_path):
    import zarr

    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    zarr.open_group(str(copy / "train" / "shard_00000.zarr"), mode="r+").attrs["format_version"] = 4
    with pytest.raises(DatasetError, match=r"format version 4, this safediff reads version 5: regenerate it \(python"):
        read_shard(copy / "train" / "shard_00000.zarr")


def _training_view(dataset: Path) -> dict:
    """Everything a training reads of a split: every shard's arrays and records, and the index."""
    view = {"index": load_index(dataset, "train").to_json()}
    for shard in sorted((dataset / "train").glob("shard_*.zarr")):
        stored = read_shard(shard)
        view[shard.name] = {k: v if k == "episodes" else np.asarray(v).tobytes() for k, v in stored.items()}
    return view


def test_random_damage_to_any_dataset_file_is_refused_or_harmless(reference, tmp_path):
    """Seeded: 50 single-byte flips and 20 truncations across every file of a smoke dataset (chunks, array
    metadata, the group's records and checksums, the index, generation.json): each is refused with an
    error naming the file's shard or split, or everything a training reads equals the original."""
    files = sorted(p for p in reference.rglob("*") if p.is_file() and p.suffix != ".md")
    original = _training_view(reference)
    rng = np.random.default_rng(2026)
    outcomes = {"refused": 0, "harmless": 0}
    for trial in range(70):
        copy = tmp_path / f"trial{trial}"
        shutil.copytree(reference, copy)
        target = copy / files[rng.integers(len(files))].relative_to(reference)
        data = bytearray(target.read_bytes())
        if trial < 50:
            data[rng.integers(len(data))] ^= 1 << int(rng.integers(8))
        else:
            data = data[: int(rng.integers(len(data)))]
        target.write_bytes(bytes(data))
        try:
            view = _training_view(copy)
        except DatasetError as err:
            where = target.relative_to(copy).parts
            assert where[0] in str(err) or any(part in str(err) for part in where), (target, err)
            outcomes["refused"] += 1
        else:
            assert view == original, f"damage to {target.relative_to(copy)} changed what a training reads"
            outcomes["harmless"] += 1
        shutil.rmtree(copy)
    assert outcomes["refused"] > 0


def test_an_array_rewritten_in_place_is_refused_and_a_resume_sees_the_change(reference, tmp_path):
    """Labels rewritten through zarr itself (valid chunks, new values) no longer match the shard's checksum;
    and the digest a resumed training compares changes with any shard's recorded checksums."""
    import zarr

    from safediff_core.data.index import content_digest

    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    before = content_digest(copy, "train")
    labels = zarr.open_array(str(copy / "train" / "shard_00001.zarr" / "labels"), mode="r+")
    labels[0] = labels[0] + 0.0625
    with pytest.raises(DatasetError, match=r"shard_00001\.zarr: array 'labels' does not match its checksum"):
        read_shard(copy / "train" / "shard_00001.zarr")
    group = zarr.open_group(str(copy / "train" / "shard_00001.zarr"), mode="r+")
    digests = dict(group.attrs["array_sha256"])
    digests["labels"] = "0" * 64
    group.attrs["array_sha256"] = digests
    assert content_digest(copy, "train") != before

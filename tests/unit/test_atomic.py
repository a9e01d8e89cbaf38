"""The one atomic writer: all or nothing, a temporary name per process, ordinary permissions."""

from __future__ import annotations

import json
import os
import stat

import pytest

from safediff_core.utils.atomic import atomic_path, temporary_name, write_json_atomic


def test_a_failed_write_leaves_the_old_file_and_no_leftover(tmp_path):
    target = write_json_atomic(tmp_path / "metrics.json", {"SuR": 1.0})
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text('{"SuR": ')
        raise RuntimeError("killed mid-write")
    assert target.read_text() == '{\n  "SuR": 1.0\n}'
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


def test_a_folder_is_renamed_into_place_whole(tmp_path):
    with atomic_path(tmp_path / "shard_00000.zarr") as tmp:
        tmp.mkdir()
        (tmp / "chunk").write_bytes(b"x")
    assert (tmp_path / "shard_00000.zarr" / "chunk").read_bytes() == b"x"
    with pytest.raises(ValueError), atomic_path(tmp_path / "shard_00001.zarr") as tmp:
        tmp.mkdir()
        raise ValueError
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shard_00000.zarr"]


def test_the_temporary_name_is_hidden_per_process_and_keeps_the_suffix(tmp_path):
    tmp = temporary_name(tmp_path / "fig.png")
    assert tmp.name == f".fig.tmp-{os.getpid()}.png"


def test_a_file_gets_ordinary_permissions_whatever_its_writer_chose(tmp_path):
    with atomic_path(tmp_path / "model.safetensors") as tmp:
        tmp.write_bytes(b"weights")
        os.chmod(tmp, 0o600)  # what safetensors does
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE((tmp_path / "model.safetensors").stat().st_mode) == 0o666 & ~umask


def test_a_measurement_into_a_folder_not_yet_made_is_written(tmp_path):
    """Minutes of measuring are never lost to a missing output folder."""
    from safediff_core.utils.measurement import write_measurement

    out = tmp_path / "new" / "deeper" / "record.json"
    record = write_measurement(out, lambda: {"x": 1.0}, lambda r: f"x = {r['figures']['x']}\n")
    assert json.loads(out.read_text())["figures"] == {"x": 1.0} == record["figures"]
    assert out.with_suffix(".md").read_text() == "x = 1.0\n"

"""One writer per folder: a live holder refuses the second writer in one line, a dead one's lock is
taken over, and the lock goes when its holder is done."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from safediff_core.errors import SafeDiffError
from safediff_core.utils.locks import LOCK_NAME, folder_lock


def test_the_lock_is_held_during_the_block_and_gone_after(tmp_path):
    with folder_lock(tmp_path, "a test") as path:
        assert path == tmp_path / LOCK_NAME and path.exists()
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_live_holder_refuses_a_second_writer(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / LOCK_NAME).write_text(f"{socket.gethostname()} {holder.pid}")
        refusal = pytest.raises(SafeDiffError, match=rf"in use by process {holder.pid} .*generate train")
        with refusal, folder_lock(tmp_path, "generate train"):
            pass
        assert (tmp_path / LOCK_NAME).exists(), "the holder's lock is left alone"
    finally:
        holder.kill()
        holder.wait()


def test_a_dead_holders_lock_is_taken_over(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / LOCK_NAME).write_text(f"{socket.gethostname()} {dead.pid}")
    with folder_lock(tmp_path, "train safediff"):
        assert (tmp_path / LOCK_NAME).read_text().split()[1] != str(dead.pid)
    assert not (tmp_path / LOCK_NAME).exists()

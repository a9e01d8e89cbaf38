"""Sweeps on a real Dask cluster (a two-process ``LocalCluster``) against one local reference: the same
evaluation, the same seed table, every row once after a worker is killed, Dask imported only when a
scheduler is named."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from safediff_core.data.generate import default_dataset_dir
from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate, write_results
from safediff_core.studies.seed_table import SeedTableConfig, run_seed_table

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.xdist_group("cluster")  # one cluster and one local reference for the module

TABLE = SeedTableConfig("smoke", methods=("oracle", "shf"), seeds=(0, 1), episodes=2, splits=("test_unseen",))
"""Two methods, the learned one from two training seeds, at ``smoke`` (See-Hear-Feel trains fastest)."""

WHERE = (
    "eval_seconds",
    "commit",
    "machine",
    "ran_on",
    "trained_in_this_call",
    "train_wall_s_this_call",
    "train_seconds",
)
"""Row fields that say where and how long, not what was measured."""


@pytest.fixture(scope="module")
def cluster():
    """Two worker processes of one thread each; each declares two ``threads`` so that a training of the
    smoke recipe (two threads) can be placed on either."""
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, resources={"threads": 2}
    ) as local_cluster:
        yield local_cluster


@pytest.fixture(scope="module")
def local_table(tmp_path_factory):
    """The local reference: the seed table trained and evaluated on this machine alone."""
    root = tmp_path_factory.mktemp("local")
    rows = run_seed_table(TABLE, root / "artifacts", root / "table.json", progress=False)
    return root, rows


def _measured(rows: list[dict]) -> str:
    """The rows without where and how long, as JSON (so that a SaR left undefined, NaN, equals itself)."""
    return json.dumps([{k: v for k, v in row.items() if k not in WHERE} for row in rows], sort_keys=True)


def _fresh_artifacts(root: Path, tmp_path: Path) -> Path:
    """An empty artifacts folder sharing the local reference's demonstrations (the trainings are new)."""
    artifacts = tmp_path / "artifacts"
    shared = default_dataset_dir(artifacts, "smoke")
    shared.parent.mkdir(parents=True)
    shared.symlink_to(default_dataset_dir(root / "artifacts", "smoke"))
    return artifacts


def test_the_seed_table_on_a_cluster_equals_the_local_one(local_table, cluster, tmp_path):
    root, local_rows = local_table
    artifacts = _fresh_artifacts(root, tmp_path)
    rows = run_seed_table(
        TABLE, artifacts, tmp_path / "table.json", progress=False, scheduler=cluster.scheduler_address
    )
    assert _measured(rows) == _measured(local_rows)
    assert all(r["ran_on"]["kind"] == "dask" and len(r["ran_on"]["machines"]) == 2 for r in rows)
    assert all(r["trained_in_this_call"] for r in rows if r["seed"] is not None), "trained on the cluster, not reused"
    for run in {r["run"] for r in rows if "run" in r}:  # the same weights, bit for bit
        local = root / "artifacts" / "smoke" / "runs" / run / "best"
        assert sorted(p.name for p in local.iterdir()) == sorted(
            p.name for p in (artifacts / "smoke" / "runs" / run / "best").iterdir()
        )
        for file in local.glob("*.safetensors"):
            assert file.read_bytes() == (artifacts / "smoke" / "runs" / run / "best" / file.name).read_bytes(), run


def test_a_table_begun_on_the_cluster_is_finished_locally_from_what_it_wrote(local_table, cluster, tmp_path):
    root, local_rows = local_table
    artifacts, results = _fresh_artifacts(root, tmp_path), tmp_path / "table.json"
    begun = dataclasses.replace(TABLE, seeds=(0,))  # the cluster stops after seed 0
    run_seed_table(begun, artifacts, results, progress=False, scheduler=cluster.scheduler_address)
    rows = run_seed_table(TABLE, artifacts, results, progress=False)
    assert _measured(rows) == _measured(local_rows)
    kinds = {r["key"]: r["ran_on"]["kind"] for r in rows}
    assert kinds == {"oracle-test_unseen": "dask", "shf-s0-test_unseen": "dask", "shf-s1-test_unseen": "local"}


def test_an_evaluation_on_a_cluster_equals_the_local_one_and_names_its_machines(local_table, cluster, tmp_path):
    root, rows = local_table
    row = next(r for r in rows if r["method"] == "shf" and r["seed"] == 1)
    stored = root / "artifacts" / "smoke" / "eval" / f"seeds-{row['key']}"
    local_metrics = json.loads((stored / "metrics.json").read_text())
    config = EvalConfig.from_record(local_metrics["config"], scheduler=cluster.scheduler_address)
    metrics, traces = evaluate(config, progress=False)
    write_results(tmp_path, metrics, traces)  # as the local run stored its own
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "traces.parquet"), pd.read_parquet(stored / "traces.parquet")
    )
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written.pop("ran_on")["kind"] == "dask" and local_metrics.pop("ran_on")["kind"] == "local"
    assert written == local_metrics, "the same metrics; where it ran is not part of the configuration"
    assert [m["worker"] for m in metrics["ran_on"]["machines"]] == sorted(cluster.scheduler_info["workers"])


def test_a_worker_killed_mid_sweep_leaves_every_row_once(cluster):
    config = EvalConfig("oracle", "test_unseen", episodes=8, workers=2)
    reference, reference_traces = evaluate(config, progress=False)
    killed: list[int] = []

    def kill_a_busy_worker() -> None:
        with distributed.Client(cluster.scheduler_address) as client:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                busy = [w for w, keys in client.processing().items() if keys]
                if busy:
                    pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    return
                time.sleep(0.05)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    metrics, traces = evaluate(dataclasses.replace(config, scheduler=cluster.scheduler_address), progress=False)
    killer.join()
    assert killed, "no worker was busy to kill"
    assert "errors" not in metrics
    pd.testing.assert_frame_equal(traces, reference_traces)  # every scenario once, each step once
    assert metrics["SuR"] == reference["SuR"] and metrics["AHF"] == reference["AHF"]


def test_dask_is_imported_only_when_a_scheduler_is_named():
    code = (
        "import sys\n"
        "from safediff_core.evaluation.config import EvalConfig\n"
        "from safediff_core.evaluation.evaluate import evaluate\n"
        "import safediff_core.studies.seed_table, safediff_core.data.generate, safediff_core.cli\n"
        "if __name__ == '__main__':\n"
        "    evaluate(EvalConfig('oracle', 'test_unseen', episodes=2, workers=2), progress=False)\n"
        "    print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=Path(__file__).parent
    )
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_a_scheduler_without_the_extra_is_one_line_naming_it(monkeypatch):
    from safediff_core.utils.executor import DaskExecutor

    with socket.create_server(("127.0.0.1", 0)) as server:
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        monkeypatch.setitem(sys.modules, "distributed", None)  # as if the extra were not installed
        with pytest.raises(ConfigError, match=r"safediff\[cluster\]"):
            DaskExecutor(address)


def test_a_training_that_no_worker_can_hold_is_refused_in_one_line(cluster):
    from safediff_core.utils.executor import DaskExecutor

    with DaskExecutor(cluster.scheduler_address) as executor, pytest.raises(ConfigError, match="--resources threads=4"):
        executor.map(lambda _state, x: x, [1], threads=4)


def _free_port() -> int:
    with socket.create_server(("127.0.0.1", 0)) as server:
        return server.getsockname()[1]


def test_a_scheduler_that_goes_away_mid_run_ends_the_command_in_one_line_and_a_rerun_finishes(tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    dask = Path(sys.executable).with_name("dask")
    started = {"start_new_session": True, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1]], **started
    )
    worker = subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1"], **started)
    try:
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "eval"
        command = [sys.executable, "-m", "safediff_core", "evaluate", "--method", "oracle", "--split", "test_unseen"]
        command += ["--episodes", "60", "--out", str(out)]
        run = subprocess.Popen([*command, "--scheduler", address], stderr=subprocess.PIPE, text=True)
        with distributed.Client(address, timeout="30s") as client:
            deadline = time.monotonic() + 120
            while not any(client.processing().values()) and time.monotonic() < deadline:
                time.sleep(0.05)
        os.killpg(scheduler.pid, signal.SIGKILL)  # the scheduler goes away with tasks in flight
        _, stderr = run.communicate(timeout=120)
        assert run.returncode == 2, stderr
        assert stderr.count("error: the scheduler") == 1 and "went away" in stderr, stderr
        assert "Traceback" not in stderr, "one line, no traceback (neither ours nor Dask's reconnection)"
        assert not (out / "metrics.json").exists()
        again = subprocess.run(command, capture_output=True, text=True, check=False, timeout=300)
        assert again.returncode == 0, again.stderr
        assert json.loads((out / "metrics.json").read_text())["episodes"] == 60
    finally:
        for process in (worker, scheduler):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()

"""``python -m safediff_core`` end to end at tiny size, and its error handling."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from safediff_core.policies.rollout import TRACE_COLUMNS

METRIC_KEYS = {
    "method",
    "split",
    "episodes",
    "SuR",
    "AHF",
    "MHF",
    "SaR95@5",
    "SaR80@5",
    "SaR95@10",
    "SaR80@10",
    "SaR95@15",
    "SaR80@15",
}


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "safediff_core", *args], capture_output=True, text=True, timeout=300)


def _evaluate(tmp_path, method: str, *extra: str) -> dict:
    out = tmp_path / method
    result = run_cli(
        "evaluate",
        "--method",
        method,
        "--split",
        "test_unseen",
        "--episodes",
        "20",
        "--workers",
        "2",
        "--out",
        str(out),
        *extra,
    )
    assert result.returncode == 0, result.stderr
    return json.loads((out / "metrics.json").read_text())


def test_evaluate_oracle_writes_the_contract(tmp_path):
    metrics = _evaluate(tmp_path, "oracle")
    assert metrics.keys() >= METRIC_KEYS
    assert metrics["episodes"] == 20 and metrics["SuR"] == 100.0 and metrics["AHF"] < 1.5
    traces = pd.read_parquet(tmp_path / "oracle" / "traces.parquet")
    assert set(TRACE_COLUMNS) <= set(traces.columns)
    assert sorted(traces.episode.unique()) == list(range(20))


def test_geometric_with_3cm_noise_is_clearly_worse(tmp_path):
    oracle = _evaluate(tmp_path, "oracle")
    geometric = _evaluate(tmp_path, "geometric", "--hinge-noise", "0.03")
    assert geometric["SuR"] <= oracle["SuR"] - 30.0
    assert geometric["AHF"] > 3 * oracle["AHF"] and geometric["MHF"] > 20.0


def test_evaluate_with_two_workers_matches_one(tmp_path):
    common = ["evaluate", "--method", "geometric", "--split", "test_seen", "--episodes", "4"]
    assert run_cli(*common, "--workers", "1", "--out", str(tmp_path / "a")).returncode == 0
    assert run_cli(*common, "--workers", "2", "--out", str(tmp_path / "b")).returncode == 0
    a = pd.read_parquet(tmp_path / "a" / "traces.parquet")
    b = pd.read_parquet(tmp_path / "b" / "traces.parquet")
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--method", "teleport", "--split", "test_seen"], "unknown method 'teleport'"),
        (["--method", "oracle", "--split", "kitchen"], "unknown split 'kitchen'"),
        (["--method", "oracle", "--split", "test_seen", "--episodes", "0"], "--episodes must be an integer in [1,"),
        (["--method", "oracle", "--split", "test_seen", "--profile", "huge"], "unknown profile 'huge'"),
        (["--method", "safediff", "--split", "test_seen"], "needs --checkpoint"),
    ],
)
def test_bad_input_gives_one_error_line_and_exit_2(tmp_path, args, message):
    result = run_cli("evaluate", *args, "--out", str(tmp_path / "x"))
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], result.stderr


def _error_lines(result: subprocess.CompletedProcess) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.strip() and not line.startswith("pybullet build")]


def test_an_unwritable_out_is_refused_before_any_work(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    common = ["evaluate", "--method", "oracle", "--split", "test_seen", "--episodes", "1"]
    result = run_cli(*common, "--out", str(blocker))
    assert result.returncode == 2 and _error_lines(result) == [
        f"error: --out {blocker} is a file, not a folder: choose a folder path"
    ]
    result = run_cli(*common, "--out", str(blocker / "run"))  # a folder inside a file: mkdir fails, even as root
    assert result.returncode == 2 and "cannot be written" in _error_lines(result)[0], result.stderr


def test_a_bad_executor_is_one_line_and_leaves_no_split_folder(tmp_path):
    result = run_cli(
        "generate",
        "--profile",
        "smoke",
        "--split",
        "onpolicy",
        "--executor",
        str(tmp_path / "nowhere"),
        "--out",
        str(tmp_path / "data"),
    )
    lines = _error_lines(result)
    assert result.returncode == 2 and len(lines) == 1 and "is not a safediff checkpoint" in lines[0], result.stderr
    assert not (tmp_path / "data" / "onpolicy").exists()


def test_failed_episodes_make_the_evaluation_exit_nonzero_and_are_counted(tmp_path, monkeypatch, capsys):
    import safediff_core.evaluation.evaluate as evaluate_module
    from safediff_core.cli import main

    real = evaluate_module.evaluate

    def one_fails(config, progress=True):
        metrics, traces = real(config, progress)
        metrics["errors"] = {"1": "RuntimeError: simulated failure"}
        return metrics, traces

    monkeypatch.setattr(evaluate_module, "evaluate", one_fails)
    code = main(["evaluate", "--method", "oracle", "--split", "test_seen", "--episodes", "2", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 1
    assert "1 of 2 failed" in captured.out and "1 of 2 episodes failed" in captured.err
    assert json.loads((tmp_path / "metrics.json").read_text())["errors"] == {"1": "RuntimeError: simulated failure"}


EVAL = ["evaluate", "--method", "oracle", "--split", "test_seen"]
GEN = ["generate", "--profile", "smoke", "--split", "train", "--episodes", "2"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([*EVAL, "--episodes", "1000000000000"], "--episodes must be an integer in [1, 1,000,000]"),
        ([*EVAL, "--seed", "-1"], "--seed must be an integer in [0, 2^63)"),
        ([*GEN, "--seed", "-1"], "--seed must be an integer in [0, 2^63)"),
        ([*EVAL, "--method", "geometric", "--hinge-noise", "nan"], "--hinge-noise must be a finite number"),
        ([*EVAL, "--execute", "0"], "--execute must be an integer in [1, 64]"),
        (
            [*EVAL, "--disturbance", "--disturbance-kind", "tool_lean", "--disturbance-size", "500"],
            "DisturbanceConfig.force_n must be in [0, 200] N, got 500.0",
        ),
        ([*EVAL, "--disturbance-size", "20"], "--disturbance-size sizes a disturbance: give --disturbance or"),
        ([*GEN, "--grasp-shift", "0.5"], "--grasp-shift must lie in"),
        ([*EVAL, "--shifts", "hinges"], "shifts apply to the real-proxy splits only"),
        (["train", "--method", "safediff", "--data", "D", "--rollout-execute", "0"], "--execute must be an integer"),
        ([*EVAL, "--execute", "17"], "--execute 17 exceeds the oracle planner's horizon of 16"),
        ([*EVAL, "--force-ablation", "mean"], "--force-ablation applies to a learned method, not 'oracle'"),
        ([*GEN, "--execute", "8"], "--execute sets the executor's planned states per plan: it needs an executor"),
        (["generate", "--split", "onpolicy", "--executor-rule", "nope"], "unknown --executor-rule 'nope'"),
        ([*GEN, "--scheduler", "nonsense://host:1"], "is not an address of the form tcp://HOST:PORT"),
        ([*GEN, "--scheduler", "tcp://127.0.0.1:1"], "no scheduler answers there"),
        (["import", "--recordings", "REC", "--split", "../escaped"], "--split '../escaped' is not a plain name"),
    ],
)
def test_bad_numbers_names_and_addresses_are_one_line_before_any_work(tmp_path, args, message):
    args = [a.replace("REC", str(tmp_path)) for a in args]
    start = time.perf_counter()
    result = run_cli(*args, "--out", str(tmp_path / "out"))
    assert result.returncode == 2, result.stderr
    assert len(_error_lines(result)) == 1 and message in result.stderr, result.stderr
    assert time.perf_counter() - start < 20, "refused at once, not after a wait"
    assert not (tmp_path / "out").exists(), "a refused command leaves no output folder"
    assert not (tmp_path.parent / "escaped").exists()


def test_paths_that_are_files_or_too_long_are_one_line(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "train").write_text("a file where the split folder goes")
    result = run_cli(*GEN, "--out", str(tmp_path / "data"))
    assert result.returncode == 2 and "is a file, not a split folder" in result.stderr, result.stderr
    (tmp_path / "imp").mkdir()
    (tmp_path / "imp" / "proxy_train").write_text("")
    (tmp_path / "rec").mkdir()
    (tmp_path / "rec" / "recording.json").write_text(json.dumps({"schema": 1}))
    np.savez(tmp_path / "rec" / "episode_00000.npz", force=np.zeros((2, 3)))
    result = run_cli("import", "--recordings", str(tmp_path / "rec"), "--out", str(tmp_path / "imp"))
    assert result.returncode == 2 and "is a file, not a split folder" in result.stderr, result.stderr
    result = run_cli(*EVAL, "--episodes", "1", "--out", str(tmp_path / ("x" * 300)))
    assert result.returncode == 2 and "is 300 characters, at most 200" in result.stderr, result.stderr
    (tmp_path / "bench_dir").mkdir()
    result = run_cli("bench", "--quick", "--out", str(tmp_path / "bench_dir"))
    assert result.returncode == 2 and "is a folder: give the path of a file" in result.stderr, result.stderr


def test_a_refused_evaluation_leaves_no_empty_out_folder(tmp_path):
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "config.json").write_text("{not json")
    result = run_cli(
        *EVAL[:2], "safediff", *EVAL[3:], "--checkpoint", str(tmp_path / "broken"), "--out", str(tmp_path / "o")
    )
    assert result.returncode == 2 and "config.json is not valid JSON" in result.stderr, result.stderr
    assert not (tmp_path / "o").exists()


def test_a_damaged_index_or_generation_record_is_one_line(tmp_path):
    data = tmp_path / "data"
    assert run_cli(*GEN, "--workers", "1", "--out", str(data)).returncode == 0
    (data / "train" / "generation.json").write_text("{garbage")
    result = run_cli("generate", "--profile", "smoke", "--split", "val", "--episodes", "1", "--out", str(data))
    assert result.returncode == 2 and "generation.json is not valid JSON" in result.stderr, result.stderr
    (data / "train" / "episodes.parquet").write_bytes(b"PAR1 not really parquet")
    result = run_cli(
        "train", "--method", "safediff", "--profile", "smoke", "--data", str(data), "--out", str(tmp_path / "r")
    )
    assert result.returncode == 2 and len(_error_lines(result)) == 1, result.stderr
    assert "episodes.parquet cannot be read" in result.stderr and not (tmp_path / "r").exists()


def test_an_import_killed_mid_way_leaves_nothing_after_the_next_run(tmp_path):
    out = tmp_path / "out"
    leftover = out / ".proxy_train.tmp-999999"  # a process id that is not running
    leftover.mkdir(parents=True)
    (leftover / "shard_00000.zarr").mkdir()
    (tmp_path / "rec").mkdir()
    (tmp_path / "rec" / "recording.json").write_text(json.dumps({"schema": 1}))
    run_cli("import", "--recordings", str(tmp_path / "rec"), "--out", str(out))  # refused: no episodes
    assert not leftover.exists()


def test_a_reference_planners_evaluation_and_demonstrations_never_load_torch(tmp_path):
    """The oracle and the demonstrator are numpy and PyBullet: loading torch (seconds per worker) for
    them would only slow every notebook's reference rows and every dataset."""
    script = (
        "import sys\n"
        "from safediff_core.evaluation.config import EvalConfig\n"
        "from safediff_core.evaluation.evaluate import evaluate\n"
        "from safediff_core.data.generate import GenerateConfig, generate\n"
        "evaluate(EvalConfig('oracle', 'test_unseen', 1), progress=False)\n"
        "assert 'torch' not in sys.modules, 'an oracle evaluation loaded torch'\n"
        f"generate(GenerateConfig(split='train', out={str(tmp_path)!r}, profile='smoke', episodes=1), progress=False)\n"
        "assert 'torch' not in sys.modules, 'generating demonstrations loaded torch'\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr

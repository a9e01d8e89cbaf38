"""``python -m safediff_core`` end to end at tiny size, and its error handling."""

from __future__ import annotations

import json
import subprocess
import sys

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
        (["--method", "oracle", "--split", "test_seen", "--episodes", "0"], "--episodes must be > 0"),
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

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

"""A tiny version of ``bench`` runs and writes every key with a measured number."""

from __future__ import annotations

import json
import subprocess
import sys

KEYS = {
    "physics_step_us",
    "env_step_us",
    "env_overhead_ratio",
    "episode_s",
    "frame_ms",
    "generate_eps_per_s_1w",
    "paper_profile_projected_hours",
    "plan_ms_p50",
    "plan_ms_p90",
    "plan_ms_p50_shf",
    "plan_ms_p50_haptic_act",
    "plan_ms_p50_unidoormanip",
    "eval_scenarios_per_s",
    "eval_scenarios_per_s_batch",
    "train_samples_per_s",
}


def test_bench_quick_writes_every_key(tmp_path):
    out = tmp_path / "bench.json"
    result = subprocess.run(
        [sys.executable, "-m", "safediff_core", "bench", "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    record = json.loads(out.read_text())
    figures = record["figures"]
    assert figures.keys() >= KEYS
    assert figures["env_overhead_ratio"] > 1.0 and figures["episode_s"] > 0
    for key, value in figures.items():
        assert value is not None, f"{key} was not measured"

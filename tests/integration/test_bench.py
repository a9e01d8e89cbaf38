"""A tiny version of ``bench`` runs and writes every key with a measured number."""

from __future__ import annotations

import json
import subprocess
import sys

KEYS = {
    "physics_step_us",
    "env_step_us",
    "env_overhead_ratio",
    "env_step_api_us",
    "env_api_floor_ratio",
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
    "eval_plan_seconds_per_scenario",
    "eval_env_seconds_per_scenario",
    "train_samples_per_s",
}


LOADED_LOW, LOADED_HIGH = 0.3, 3.0
"""How far a profile's parts may sum from the whole it times with a few repeats each: on a quiet machine
they agree within 10-20% (``benchmarks/results/*_profile.md``), but the test lane shares two cores with
the notebooks, and a whole timed while the other worker ran was seen at 2.5x its parts. A profile that
misses most of the whole or counts it several times over is still caught."""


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


def test_plan_profile_accounts_for_the_plan(tmp_path):
    """The profile's parts are consistent: kernels are a part of a forward pass, ten forward passes
    (plus encoding) are about a plan, and the traced network computes the same noise (Inductor's
    minute of compiling is left to the benchmark run)."""
    from safediff_core.perf.plan_profile import write_plan_profile

    record = write_plan_profile(tmp_path / "plan_profile.json", threads=1, repeats=3, inductor=False)
    f = record["figures"]
    assert 0 < f["kernel_ms_per_forward"] < f["profiled_ms_per_forward"]
    assert f["ops_per_forward"] > 100 and f["weights_mb"] > 10
    parts = f["sample_steps"] * f["forward_ms"] + f["encode_ms"]
    assert LOADED_LOW * f["plan_ms"] < parts < LOADED_HIGH * f["plan_ms"]
    assert f["torchscript_max_abs_diff"] < 1e-4 and "inductor_forward_ms" not in f
    assert "| plan (eager) |" in (tmp_path / "plan_profile.md").read_text()


def test_train_profile_accounts_for_the_step(tmp_path):
    """The phases of a training step are each measured and together about the step; the bit-identity
    checks of the two arithmetic-changing speed-ups compare real parameters (booleans, not missing)."""
    from safediff_core.perf.train_profile import write_train_profile

    record = write_train_profile(tmp_path / "train_profile.json", threads=2, batch_size=8, repeats=2)
    f = record["figures"]
    parts = f["batch_ms"] + f["forward_ms"] + f["backward_ms"] + f["optimizer_ms"] + f["ema_ms"]
    assert all(f[k] > 0 for k in ("batch_ms", "forward_ms", "backward_ms", "optimizer_ms", "ema_ms"))
    assert LOADED_LOW * f["step_ms"] < parts < LOADED_HIGH * f["step_ms"]
    assert 0 < f["image_encoder_forward_backward_ms"] < f["forward_ms"] + f["backward_ms"]
    assert f["reference_repeatable"] is True  # else the identity checks below would mean nothing
    assert isinstance(f["fused_adamw_bit_identical"], bool) and isinstance(f["one_thread_bit_identical"], bool)
    assert f["two_processes_samples_per_s_bound"] == 2 * f["one_thread_samples_per_s"]
    assert "| one training step |" in (tmp_path / "train_profile.md").read_text()

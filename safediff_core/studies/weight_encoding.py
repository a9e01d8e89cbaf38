"""What the shipped models' int8 weights (``models.weight_encoding``) cost in closed loop: every
model against the float32 run it was exported from, on the same scenarios.

The closed loop amplifies any change of the weights (another CPU's last bits move a per-episode
mean harmful force by ~1e-3 N), so the comparison is paired: per scenario, the int8 model's mean
harmful force minus the float32 model's, and the scenarios where one opens the door and the other
does not.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pandas as pd

from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate
from safediff_core.models.checkpoint import load_checkpoint, save_checkpoint
from safediff_core.shipping import episode_outcomes, shipped_sources
from safediff_core.utils.measurement import write_measurement


def _closed_loop(method: str, checkpoint: Path, episodes: int, seed: int, workers: int) -> tuple[dict, pd.DataFrame]:
    config = EvalConfig(
        method, "test_unseen", episodes, seed=seed, workers=workers, checkpoint=str(checkpoint), batch=20
    )
    metrics, traces = evaluate(config, progress=False)
    return metrics, pd.DataFrame(episode_outcomes(traces)).set_index("episode")


def encoding_comparison(runs: dict[str, Path], episodes: int = 20, seed: int = 0, workers: int = 2) -> pd.DataFrame:
    """One row per model of ``runs`` (name -> run folder): file sizes, SuR and AHF with float32 and
    int8 weights on ``episodes`` ``test_unseen`` scenarios, and the paired per-scenario differences."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, run in runs.items():
            model, normalizer, meta = load_checkpoint(Path(run) / "best")
            method = meta["method"]
            checkpoints = {
                "float32": Path(run) / "best",
                "int8": save_checkpoint(Path(tmp) / name, model, method, normalizer, encoding="int8"),
            }
            scored = {k: _closed_loop(method, c, episodes, seed, workers) for k, c in checkpoints.items()}
            (m32, e32), (m8, e8) = scored["float32"], scored["int8"]
            difference = e8["mean_harmful_N"] - e32["mean_harmful_N"]
            rows.append(
                {
                    "model": name,
                    "method": method,
                    "float32_MB": (checkpoints["float32"] / "model.safetensors").stat().st_size / 1e6,
                    "int8_MB": (checkpoints["int8"] / "model.safetensors").stat().st_size / 1e6,
                    "SuR_float32": m32["SuR"],
                    "SuR_int8": m8["SuR"],
                    "AHF_float32": m32["AHF"],
                    "AHF_int8": m8["AHF"],
                    "mean_episode_difference_N": float(difference.mean()),
                    "max_abs_episode_difference_N": float(difference.abs().max()),
                    "success_disagreements": int((e8["success"] != e32["success"]).sum()),
                }
            )
    return pd.DataFrame(rows)


def encoding_record_markdown(record: dict) -> str:
    """The markdown of a record written by ``benchmarks/weight_encoding.py``."""
    figures, machine = record["figures"], record["machine"]
    table = pd.DataFrame(figures["rows"])
    return (
        f"int8 against float32 weights, every shipped model on the same {figures['episodes']} test_unseen "
        f"scenarios (base seed {figures['seed']}); episode difference = int8 minus float32 mean harmful force "
        f"per scenario. Commit `{record['git_commit'][:12]}`, {machine['cpu_count']} cores "
        f"({machine['processor']}), {record['wall_time_s']:.0f} s.\n\n"
        + table.to_markdown(index=False, floatfmt=".3f")
        + f"\n\nTotal: {table['float32_MB'].sum():.1f} MB as float32, {table['int8_MB'].sum():.1f} MB as int8.\n"
    )


def main(artifacts: Path, out: Path, *, episodes: int = 20) -> str:
    """``benchmarks/weight_encoding.py``: every model ``make reproduce`` ships (its trained runs under
    ``artifacts``), int8 against float32 on the same ``episodes`` scenarios, as the record ``out`` with its
    markdown beside it (returned)."""
    main_runs, proxy_runs = shipped_sources(artifacts, "quick")
    runs = {**main_runs, **proxy_runs}
    missing = [name for name, run in runs.items() if not (run / "best" / "config.json").exists()]
    if missing:
        raise ConfigError(f"no trained run for {', '.join(missing)} under {artifacts}: run make reproduce first")

    def measure() -> dict:
        rows = json.loads(encoding_comparison(runs, episodes=episodes).to_json(orient="records"))
        return {"episodes": episodes, "seed": 0, "runs": {k: v.name for k, v in runs.items()}, "rows": rows}

    write_measurement(out, measure, encoding_record_markdown)
    return Path(out).with_suffix(".md").read_text()

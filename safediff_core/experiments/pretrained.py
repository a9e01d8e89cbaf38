"""Shipping the trained ``quick`` models (``training.shipped`` says where they live) and checking
that a shipped model does what it recorded.

:func:`export_pretrained` stores a run's selected checkpoint with int8 weights
(``models.weight_encoding``), its training log, provenance and ``check.json``: the model's closed
loop on :data:`CHECK_EPISODES` ``test_unseen`` scenarios. :func:`check_pretrained` loads a shipped
model and measures the same scenarios again. ``make reproduce`` calls :func:`refresh_pretrained`
after its notebooks, so the shipped models are always those of the last reproduction: the five
main-simulator planners of notebooks 02-05 and the four real-proxy trainings of notebook 06.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from safediff_core.data.generate import default_dataset_dir
from safediff_core.experiments.evaluate import evaluate
from safediff_core.experiments.methods import LEARNED_METHODS, EvalConfig
from safediff_core.experiments.table2 import trained_recipe_runs
from safediff_core.models.checkpoint import load_checkpoint, save_checkpoint
from safediff_core.training.runs import run_dir_for, run_is_complete
from safediff_core.training.shipped import (
    PRETRAINED_DIR,
    SHIPPED_ENCODING,
    SHIPPED_PROFILES,
    PretrainedError,
    ShippedModel,
)
from safediff_core.utils.atomic import temporary_name, write_json_atomic
from safediff_core.utils.provenance import Stopwatch, write_provenance

CHECK_EPISODES = 2
"""``test_unseen`` scenarios (base seed 0, run in lockstep) that ``check.json`` records."""

CHECK_TOLERANCE_N = 0.25
"""How far a re-measured episode's mean or peak harmful force may lie from ``check.json``. The
closed loop amplifies another CPU's last-bit differences (the simulator alone drifts by ~1e-3 N);
a model with other weights (another method's, an untrained one) is off by newtons."""


def _check_config(method: str, checkpoint: Path) -> EvalConfig:
    return EvalConfig(
        method=method,
        split="test_unseen",
        episodes=CHECK_EPISODES,
        seed=0,
        checkpoint=str(checkpoint),
        batch=CHECK_EPISODES,
    )


def episode_outcomes(traces) -> list[dict]:
    """Per episode of ``traces``: success and the mean and peak harmful force, the figures a shipped
    model's check (and ``perf.weight_encoding``'s paired comparison) compares."""
    return [
        {
            "episode": int(episode),
            "success": bool(trace["success"].iloc[0]),
            "mean_harmful_N": float(trace["harmful_force"].mean()),
            "max_harmful_N": float(trace["harmful_force"].max()),
        }
        for episode, trace in traces.groupby("episode")
    ]


def measure_check(method: str, checkpoint: Path) -> dict:
    """What ``checkpoint`` does on the check scenarios: per episode, success and harmful force."""
    config = _check_config(method, checkpoint)
    metrics, traces = evaluate(config, progress=False)
    record = {k: v for k, v in config.record().items() if k != "checkpoint"}
    return {"config": record, "episodes": episode_outcomes(traces), "SuR": metrics["SuR"], "AHF": metrics["AHF"]}


def check_deviations(recorded: dict, measured: dict, tolerance_n: float = CHECK_TOLERANCE_N) -> list[str]:
    """Each way ``measured`` departs from ``recorded`` (empty: the model does what it recorded)."""
    if recorded["config"] != measured["config"]:
        return [f"measured on {measured['config']}, recorded on {recorded['config']}"]
    problems = []
    for old, new in zip(recorded["episodes"], measured["episodes"], strict=True):
        where = f"episode {old['episode']}"
        if old["success"] != new["success"]:
            problems.append(f"{where}: success {new['success']}, recorded {old['success']}")
        for key in ("mean_harmful_N", "max_harmful_N"):
            if abs(old[key] - new[key]) > tolerance_n:
                problems.append(f"{where}: {key} {new[key]:.3f}, recorded {old[key]:.3f} (tolerance {tolerance_n} N)")
    return problems


def check_pretrained(profile: str, name: str, root: Path = PRETRAINED_DIR) -> list[str]:
    """Load the shipped model ``name``, re-measure its check scenarios, and list what differs from
    ``check.json``."""
    model = ShippedModel(profile, name, root)
    path = model.folder / "check.json"
    if not path.exists():
        raise PretrainedError(f"{path} is missing: no shipped model {name!r} at profile {profile}")
    _, _, meta = load_checkpoint(model.checkpoint)  # a clear error for a broken checkpoint first
    return check_deviations(json.loads(path.read_text()), measure_check(meta["method"], model.checkpoint))


def export_pretrained(run_dir: Path, name: str, profile: str, seed: int, root: Path = PRETRAINED_DIR) -> Path:
    """Ship ``run_dir``'s selected checkpoint as ``pretrained/<profile>/<name>/`` (int8 weights, its
    training log, provenance and check). The folder is assembled beside its place and swapped in
    whole, so an interrupted export leaves the previous shipped model as it was."""
    clock = Stopwatch()
    run_dir = Path(run_dir)
    model, normalizer, meta = load_checkpoint(run_dir / "best")
    method = meta["method"]
    target = ShippedModel(profile, name, root).folder
    staging = temporary_name(target)
    shutil.rmtree(staging, ignore_errors=True)
    try:
        written = ("format", "method", "weights_sha256", "weight_encoding", "model_config", "diffusion_config")
        kept = {k: v for k, v in meta.items() if k not in written}  # save_checkpoint writes those
        save_checkpoint(staging / "best", model, method, normalizer, extra=kept, encoding=SHIPPED_ENCODING)
        shutil.copyfile(run_dir / "train_log.csv", staging / "train_log.csv")
        write_json_atomic(staging / "check.json", measure_check(method, staging / "best"))
        write_provenance(
            staging / "provenance.json",
            profile=profile,
            seed=seed,
            wall_time_s=clock.elapsed,
            produced_by=f"{__name__}.export_pretrained",
            source_run=run_dir.name,
            source_weights_sha256=meta["weights_sha256"],
            method=method,
            weight_encoding=SHIPPED_ENCODING,
        )
        _swap_in(staging, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _swap_in(staging: Path, target: Path) -> None:
    """Replace the folder ``target`` by ``staging`` (two renames; the old one is removed after)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    old = target.with_name(f".{target.name}.old")
    shutil.rmtree(old, ignore_errors=True)
    if target.exists():
        target.rename(old)
    staging.rename(target)
    shutil.rmtree(old, ignore_errors=True)


def refresh_pretrained(
    artifacts_dir: Path, profile: str, seed: int = 0, root: Path = PRETRAINED_DIR
) -> dict[str, Path]:
    """Ship the notebooks' completed runs (``make reproduce`` calls this after its notebooks): every
    learned method's main-simulator run, named by the method, and notebook 06's real-proxy trainings,
    named by their Table 2 recipe. Only at the shipped profiles and training seed 0, the notebooks'
    default."""
    if profile not in SHIPPED_PROFILES or seed != 0:
        return {}
    proxy_runs = trained_recipe_runs(artifacts_dir, profile, seed)
    return {
        name: export_pretrained(run, name, profile, seed, root)
        for name, run in shipped_sources(artifacts_dir, profile, seed).items()
        if run_is_complete(run, profile, proxy=name in proxy_runs, seed=seed)
        and not _already_shipped(profile, name, run, seed, root)
    }


def shipped_sources(artifacts_dir: Path, profile: str, seed: int = 0) -> dict[str, Path]:
    """Name -> the run folder ``make reproduce`` ships under that name (complete or not): every
    learned method's main-simulator run and notebook 06's real-proxy trainings."""
    data = default_dataset_dir(artifacts_dir, profile, seed)
    runs = {m: run_dir_for(artifacts_dir, profile, m, data, seed) for m in LEARNED_METHODS}
    return runs | trained_recipe_runs(artifacts_dir, profile, seed)


def _already_shipped(profile: str, name: str, run: Path, seed: int, root: Path) -> bool:
    """The shipped model ``name`` was exported from ``run`` (the folder, whose name fingerprints the
    recipe, model and sampler) and its selected weights, in today's encoding: exporting it again would
    only rewrite its provenance (a ``make reproduce ONLY=...`` that trained nothing). The same weights
    from another run folder are exported again: a changed sampler (DDIM steps) trains bit-identical
    weights and plans, and records, differently."""
    shipped = ShippedModel(profile, name, root)
    if not shipped.available(seed):
        return False
    source = json.loads((Path(run) / "best" / "config.json").read_text())["weights_sha256"]
    provenance = shipped.provenance()
    return (
        provenance.get("source_run") == Path(run).name
        and provenance.get("source_weights_sha256") == source
        and provenance.get("weight_encoding") == SHIPPED_ENCODING
    )

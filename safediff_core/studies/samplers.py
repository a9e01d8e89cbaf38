"""Samplers against the closed loop: DDIM at several step counts, flow matching and a distilled
one-pass student, on the same scenarios, with their plan latency and a paired non-inferiority test.

A sampler is worth its latency only if the closed loop does not pay for it. Every entry of a table is
one checkpoint planned with one number of network passes; all entries run on the same test scenarios,
so each can be compared with a reference entry (DDIM with two steps, the default) **paired by
scenario**: every bootstrap resample draws the same scenarios for both, and the differences
``SuR(entry) - SuR(reference)`` and ``AHF(entry) - AHF(reference)`` get their own 95 % intervals.
Non-inferiority is a margin on those differences (:data:`NON_INFERIORITY`): the entry may lose at
most 3 success points and add at most 0.3 N of mean harmful force, judged on the point estimates
with the intervals reported beside them.

Latency is the deployment path's: one plan at batch 1 on one thread through the traced network
(:mod:`safediff_core.models.traced`), the figure a 10 Hz controller waits for.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from safediff_core.data.generate import ensure_dataset
from safediff_core.data.windows import WindowDataset
from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate
from safediff_core.models.checkpoint import load_checkpoint
from safediff_core.models.diffusion import DiffusionConfig
from safediff_core.models.latency import model_latency_ms
from safediff_core.paths import profile_dir, relative_to_root
from safediff_core.shipping import shipped_run
from safediff_core.studies.table1 import interval_cell, interval_scores, paired_differences
from safediff_core.utils.measurement import write_measurement

NON_INFERIORITY = {"SuR": -3.0, "AHF": 0.3}
SPREAD = {"episodes": 4, "draws": 8}
"""The demonstrations and starting noises :func:`sampler_table` measures each entry's plan spread on."""
"""The largest loss an entry may show against the reference: SuR points lower, AHF newtons higher."""


SAMPLER_VARIANTS = ("ddim-small", "flow-small", "distilled")
"""The one- or two-pass candidates :func:`train_variants` trains, each on the student's network
(``training.recipes.STUDENT_DIMS``) with the profile's recipe: DDIM trained from scratch, flow matching
trained from scratch (velocity regression, Euler steps), and a student distilled from the teacher."""


def train_variants(
    method: str,
    dataset_dir: Path,
    teacher: Path,
    out_root: Path,
    variants: tuple[str, ...] = SAMPLER_VARIANTS,
    profile: str = "quick",
    seed: int = 0,
    epochs: int | None = None,
) -> dict[str, Path]:
    """Train each of ``variants`` of ``method`` into ``out_root/<method>-<variant>`` (resumed, or reused
    when complete); returns the run folders. The student's network and the profile's recipe for all,
    so that the sampler is the only difference between them; ``epochs`` overrides the recipe's (the
    folder then ends in ``-<epochs>ep``)."""
    from safediff_core.training import TrainingData, student_configs, train_config_for_profile, train_planner
    from safediff_core.training.runs import run_is_complete

    network, distilled = student_configs(profile, method)
    samplers = {
        "ddim-small": DiffusionConfig(sample_steps=2),
        "flow-small": DiffusionConfig(sampler="flow", sample_steps=2),
        "distilled": distilled,
    }
    unknown = sorted(set(variants) - set(samplers))
    if unknown:
        raise ConfigError(f"unknown sampler variants {unknown}: choose from {list(samplers)}")
    runs = {}
    for variant in variants:
        data = TrainingData(Path(dataset_dir), teacher=Path(teacher) if variant == "distilled" else None)
        runs[variant] = Path(out_root) / (f"{method}-{variant}" + (f"-{epochs}ep" if epochs else ""))
        config = train_config_for_profile(profile, seed=seed, epochs=epochs)
        # a complete run is reused: a distillation's set-up alone takes a minute
        if not run_is_complete(runs[variant], profile, seed=seed, epochs=config.epochs):
            train_planner(data, runs[variant], method, network, config, samplers[variant], progress=True)
    return runs


@dataclass(frozen=True)
class SamplerEntry:
    """One row: a checkpoint planned with ``steps`` network passes (``None``: its own setting)."""

    label: str
    checkpoint: Path
    steps: int | None = None


def non_inferior(row: dict) -> bool:
    """Within :data:`NON_INFERIORITY` of the reference on both differences' point estimates."""
    return row["dSuR"] >= NON_INFERIORITY["SuR"] and row["dAHF"] <= NON_INFERIORITY["AHF"]


def sampler_table(
    entries: list[SamplerEntry],
    method: str,
    reference: str,
    split: str = "test_unseen",
    episodes: int = 40,
    seed: int = 0,
    workers: int = 2,
    dataset_dir: Path | None = None,
) -> pd.DataFrame:
    """One row per entry: its closed loop on ``episodes`` scenarios of ``split`` (the eager network),
    the traced plan latency at batch 1 on one thread (:func:`interleaved_latency_ms`), the
    evaluation's throughput (``workers`` processes, 20 environments in lockstep each, worker start-up
    included), its paired differences from the entry labelled ``reference`` and, given the training
    ``dataset_dir``, how the starting noise moves its plans (:func:`plan_spread`)."""
    traces, rows, models = {}, [], []
    for entry in entries:
        config = EvalConfig(
            method, split, episodes, seed=seed, workers=workers, checkpoint=str(entry.checkpoint), batch=20,
            sample_steps=entry.steps,
        )  # fmt: skip
        start = time.perf_counter()
        metrics, traces[entry.label] = evaluate(config, progress=False)
        seconds = time.perf_counter() - start
        model, _, _ = load_checkpoint(Path(entry.checkpoint))
        steps = entry.steps or model.diffusion_config.sample_steps
        models.append((model, steps))
        rows.append(
            {
                "label": entry.label,
                "checkpoint": relative_to_root(entry.checkpoint),
                "sampler": model.diffusion_config.sampler,
                "passes": steps,
                "parameters_M": sum(p.numel() for p in model.parameters()) / 1e6,
                "train_s": _training_seconds(Path(entry.checkpoint)),
                "eval_scenarios_per_s": episodes / seconds,
                "failed_episodes": len(metrics.get("errors", {})),
                **interval_scores(traces[entry.label], ("SuR", "AHF", "MHF")),
                **(plan_spread(entry.checkpoint, dataset_dir, entry.steps, **SPREAD) if dataset_dir else {}),
            }
        )
    if reference not in traces:
        raise ValueError(f"reference {reference!r} is not one of the entries' labels {list(traces)}")
    for row, latency in zip(rows, interleaved_latency_ms(models), strict=True):
        row["plan_ms_p50_traced"] = latency
    for row in rows:
        row.update(paired_differences(traces[row["label"]], traces[reference]))
        row["non_inferior"] = non_inferior(row)
    return pd.DataFrame(rows)


def _training_seconds(run: Path) -> float:
    """The wall time of the run that trained a checkpoint folder's model, from its log (set-up, such as a
    distillation's teacher plans, included); NaN without a log."""
    from safediff_core.training.runs import read_train_log

    log = read_train_log(run)
    return float(log["seconds"].iloc[-1]) if len(log) else float("nan")


def interleaved_latency_ms(models: list[tuple[torch.nn.Module, int]], rounds: int = 5, plans: int = 30) -> list[float]:
    """Traced plan latency at batch 1 on one thread of each (model, passes), in ``rounds`` rounds that
    time every model in turn; per model the median over rounds of each round's median. On a shared
    machine the speed drifts by tens of per cent over minutes; interleaving gives each model the same
    drift, so their ratios hold even where the absolute times move."""

    def one_round() -> list[float]:
        return [model_latency_ms(model, passes, plans=plans, threads=1, traced=True) for model, passes in models]

    per_round = [one_round() for _ in range(rounds)]
    return [float(np.median(column)) for column in zip(*per_round, strict=True)]


def sampler_record(
    entries: list[SamplerEntry], method: str, reference: str, episodes: int, dataset_dir: Path, seed: int = 0
) -> dict:
    """:func:`sampler_table` as the record ``benchmarks/samplers.py`` writes."""
    table = sampler_table(entries, method, reference, episodes=episodes, seed=seed, dataset_dir=dataset_dir)
    where = {"split": "test_unseen", "episodes": episodes, "seed": seed, "method": method, "reference": reference}
    return {**where, "rows": json.loads(table.to_json(orient="records"))}


def sampler_markdown(record: dict) -> str:
    """The markdown of a record written by ``benchmarks/samplers.py`` (figures, commit, machine)."""
    figures, machine = record["figures"], record["machine"]
    lines = [
        f"Samplers against the closed loop, {figures['method']}: {figures['episodes']} {figures['split']} scenarios "
        f"(base seed {figures['seed']}), 95 % scenario-bootstrap intervals; differences paired by scenario "
        f"against `{figures['reference']}` (non-inferior: SuR at most {-NON_INFERIORITY['SuR']:g} points lower "
        f"and AHF at most {NON_INFERIORITY['AHF']:g} N higher); plan latency at batch 1, one thread, traced; "
        f"training time from each run's log. "
        f"Commit `{record['git_commit'][:12]}`, {machine['cpu_count']} cores ({machine['processor']}), "
        f"{record['wall_time_s']:.0f} s. Noise spread and label error (:func:`plan_spread`): the first "
        f"{SPREAD['episodes']} training demonstrations, {SPREAD['draws']} starting noises per window.",
        "",
        "| entry | sampler | passes | params (M) | train s | plan ms | eval scenarios/s | SuR (%) | AHF (N) | MHF (N) "
        "| dSuR | dAHF (N) | non-inferior | noise spread (mm) | label error (mm) | checkpoint |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in figures["rows"]:
        lines.append(
            f"| {row['label']} | {row['sampler']} | {row['passes']} | {row['parameters_M']:.2f} | "
            f"{row.get('train_s', float('nan')):.0f} | "
            f"{row['plan_ms_p50_traced']:.1f} | {row['eval_scenarios_per_s']:.2f} | "
            f"{interval_cell(row, 'SuR', 0)} | {interval_cell(row, 'AHF', 2)} | "
            f"{interval_cell(row, 'MHF', 1)} | {interval_cell(row, 'dSuR', 1)} | {interval_cell(row, 'dAHF', 2)} | "
            f"{'yes' if row['non_inferior'] else 'no'} | {row['spread_mm']:.2f} | {row['error_mm']:.1f} | "
            f"`{row['checkpoint']}` |"
        )
    return "\n".join(lines) + "\n"


def plan_spread(
    checkpoint: Path, dataset_dir: Path, steps: int | None = None, episodes: int = 8, draws: int = 16, seed: int = 0
) -> dict[str, float]:
    """What the starting noise does to a sampler's plans, in millimetres, over every window of the first
    ``episodes`` demonstrations of ``dataset_dir``'s ``train`` split, ``draws`` noises each:

    * ``spread_mm``: the planned positions' standard deviation across the noises (mean over windows and
      planned states): how much of the noise leaks into the plan;
    * ``error_mm``: the planned positions' distance from the demonstration's label (mean over windows,
      states and noises).

    A sampler that denoises fully maps every noise to one plan (spread near zero); one pass of a
    network trained on every noise level must guess the plan from pure noise in one regression, and
    whatever of the noise it has not learnt to ignore moves the plan."""
    model, normalizer, _ = load_checkpoint(Path(checkpoint))
    windows = WindowDataset(Path(dataset_dir), "train", list(range(episodes)), normalizer=normalizer)
    tensors = windows.tensors()
    n = len(windows)
    image = tensors["image"].permute(0, 3, 1, 2).float().div(255.0).repeat_interleave(draws, 0)
    state = tensors["state"].repeat_interleave(draws, 0)
    force = tensors["force_history"].repeat_interleave(draws, 0)
    shape = (n * draws, model.model_config.horizon, model.model_config.state_dim)
    noise = torch.randn(shape, generator=torch.Generator().manual_seed(seed))
    plans = model.sample(image, state, force, steps=steps, initial_noise=noise).numpy()
    states = np.repeat(windows.states, draws, axis=0)
    positions = normalizer.unnormalize_label(plans, states)[..., :3].reshape(n, draws, -1, 3)
    labels = windows.labels[:, None, :, :3]
    spread = np.linalg.norm(positions.std(axis=1), axis=-1).mean()
    error = np.linalg.norm(positions - labels, axis=-1).mean()
    return {"spread_mm": 1e3 * float(spread), "error_mm": 1e3 * float(error), "windows": n, "draws": draws}


def main(
    artifacts: Path,
    results_dir: Path,
    *,
    method: str = "safediff",
    teacher: Path | None = None,
    episodes: int = 150,
    seed: int = 0,
    variants: Sequence[str] = SAMPLER_VARIANTS,
    epochs: int | None = None,
    ddim_steps: Sequence[int] = (1, 2, 10),
    student: Path | None = None,
) -> str:
    """``benchmarks/samplers.py``: the candidate samplers of ``method`` trained where missing (training seed
    ``seed``, ``epochs`` or the recipe's), scored beside ``teacher`` (default: the shipped ``quick`` model) at
    each of ``ddim_steps`` and DDIM 2 (the reference) on ``episodes`` paired scenarios, with ``student``
    if given; the record ``samplers_<method>[-<epochs>ep].json`` is written into ``results_dir`` with its
    markdown, which is returned."""
    teacher = teacher or shipped_run("quick", method)
    if teacher is None:
        raise ConfigError(f"no shipped quick model of {method!r} to be the teacher: pass --teacher RUN_DIR")
    dataset = ensure_dataset(artifacts, "quick", seed=0)
    runs = train_variants(
        method,
        dataset,
        teacher,
        profile_dir(artifacts, "quick") / "sampler_study",
        tuple(variants),
        seed=seed,
        epochs=epochs,
    )
    entries = [SamplerEntry(f"ddim-{k}", teacher, k) for k in sorted({2, *ddim_steps})]
    suffix = f"-{epochs}ep" if epochs else ""
    for name in ("ddim-small", "flow-small"):
        entries += [SamplerEntry(f"{name}{suffix}-{k}", runs[name], k) for k in (1, 2) if name in runs]
    if "distilled" in runs:
        entries.append(SamplerEntry(f"distilled{suffix}", runs["distilled"]))
    if student is not None:
        entries.append(SamplerEntry("student", student))
    out = Path(results_dir) / f"samplers_{method}{suffix}.json"
    write_measurement(out, lambda: sampler_record(entries, method, "ddim-2", episodes, dataset), sampler_markdown)
    return out.with_suffix(".md").read_text()

"""Training-seed studies: train one learned method from several seeds and score each run on test scenarios.

A closed-loop number of one training run says little about a method: two seeds of the same recipe
can differ by tens of success points. :func:`train_and_score` trains one (method, variant, seed) and
evaluates its selected and its last checkpoint on the same test scenarios; :func:`seed_summary`
reports the mean and spread across seeds next to each run's scenario bootstrap interval. A study is a
list of rows kept in a JSON file (:func:`run_study`), appended one finished run at a time, so an
interrupted study resumes with the runs it lacks.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pandas as pd

from safediff_core.data.generate import GenerateConfig, default_dataset_dir, generate
from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate
from safediff_core.models.common import PlanIOConfig
from safediff_core.models.diffusion import DiffusionConfig
from safediff_core.models.registry import default_config
from safediff_core.paths import profile_dir
from safediff_core.studies.table1 import interval_scores
from safediff_core.training.loop import TrainingData, train_planner
from safediff_core.training.recipes import (
    diffusion_config_for_profile,
    model_config_for_profile,
    train_config_for_profile,
)
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import machine_description
from safediff_core.utils.results_log import ResultsLog

SCORED_METRICS = ("SuR", "AHF", "MHF", "SaR95@5")


@dataclass(frozen=True)
class StudyRun:
    """One training run of a study: ``variant`` names a change of the profile's model config
    (``model_overrides``) and diffusion config (``diffusion_overrides``, diffusion methods only)."""

    method: str
    seed: int
    variant: str = "default"
    model_overrides: dict = field(default_factory=dict)
    train_overrides: dict = field(default_factory=dict)
    diffusion_overrides: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return f"{self.method}-{self.variant}-s{self.seed}"

    def model_config(self, profile: str) -> PlanIOConfig:
        base = model_config_for_profile(profile, self.method)
        overrides = {k: tuple(v) if isinstance(v, list) else v for k, v in self.model_overrides.items()}
        return default_config(self.method, type(base)(**{**asdict(base), **overrides}))

    def diffusion_config(self, profile: str) -> DiffusionConfig | None:
        """The profile's schedule and sampler (what ``make reproduce`` trains with), then the overrides."""
        base = diffusion_config_for_profile(profile, self.method)
        if not self.diffusion_overrides:
            return base
        return DiffusionConfig(**{**asdict(base or DiffusionConfig()), **self.diffusion_overrides})


_CPU_NET = {"dims": [32, 64, 128]}
STUDY_VARIANTS: dict[str, dict[str, dict]] = {
    "default": {},
    "paper": {"diffusion": {"prediction_type": "epsilon"}},
    "paper-x0": {"diffusion": {"prediction_type": "sample"}},
    "cpu": {"model": _CPU_NET, "diffusion": {"prediction_type": "epsilon"}},
    "cpu-noori": {
        "model": {**_CPU_NET, "robot_state_parts": ["position", "twist", "qd"]},
        "diffusion": {"prediction_type": "epsilon"},
    },
    "cpu-x0": {"model": _CPU_NET, "diffusion": {"prediction_type": "sample"}},
}
"""Model- and diffusion-config changes by name: ``default`` changes nothing (any method); ``paper``
is the paper's U-Net (dims 32-64-128-256), ``cpu`` a CPU-sized one (dims 32-64-128), both predicting
the noise (the parameterisation the first studies ran with); ``cpu-noori`` reads the robot state
without its orientation and joint positions; the ``-x0`` variants predict the clean plan (the
default since)."""


def study_runs(specs: list[str], variant: str, tag: str = "", epochs: int | None = None) -> list[StudyRun]:
    """The runs of ``METHOD:SEED[,SEED...]`` specs under one of :data:`STUDY_VARIANTS` (``tag`` names a
    run folder of its own; ``epochs`` instead of the profile's)."""
    if variant not in STUDY_VARIANTS:
        raise ConfigError(f"unknown study variant {variant!r}: choose one of {', '.join(STUDY_VARIANTS)}")
    name = f"{variant}-{tag}" if tag else variant
    train = {"epochs": epochs} if epochs else {}
    changes = STUDY_VARIANTS[variant]
    runs = []
    for spec in specs:
        method, _, seeds = spec.partition(":")
        if not seeds:
            raise ConfigError(f"run spec {spec!r}: expected METHOD:SEED[,SEED...]")
        for seed in seeds.split(","):
            runs.append(
                StudyRun(method, int(seed), name, changes.get("model", {}), train, changes.get("diffusion", {}))
            )
    return runs


def score_checkpoint(
    checkpoint: Path, method: str, split: str, episodes: int, seed: int, workers: int, sample_steps: int | None = None
) -> dict:
    """Evaluate a checkpoint on ``episodes`` scenarios of ``split``: each scored metric with its 95%
    scenario-bootstrap interval (``<metric>_ci``) and the number of failed episodes."""
    config = EvalConfig(
        method,
        split,
        episodes,
        seed=seed,
        workers=workers,
        checkpoint=str(checkpoint),
        batch=20,
        sample_steps=sample_steps,
    )
    metrics, traces = evaluate(config, progress=False)
    return {"failed_episodes": len(metrics.get("errors", {})), **interval_scores(traces, SCORED_METRICS)}


def train_and_score(
    run: StudyRun,
    dataset_dir: Path,
    runs_dir: Path,
    profile: str = "quick",
    split: str = "test_unseen",
    episodes: int = 40,
    scenario_seed: int = 0,
    workers: int = 2,
) -> dict:
    """Train ``run`` at ``profile``'s recipe into ``runs_dir/<name>`` and score ``best/`` and ``last/``."""
    config = train_config_for_profile(profile, seed=run.seed, **run.train_overrides)
    model_config = run.model_config(profile)
    start = time.perf_counter()
    report = train_planner(
        TrainingData(Path(dataset_dir)),
        Path(runs_dir) / run.name,
        run.method,
        model_config=model_config,
        train_config=config,
        diffusion_config=run.diffusion_config(profile),
        progress=False,
    )
    train_s = time.perf_counter() - start
    row = {
        **asdict(run),
        "name": run.name,
        "profile": profile,
        "train_seconds": round(report.seconds, 1),
        "steps": report.log[-1]["steps"],
        "windows": report.windows,
        "selected_epoch": report.best["epoch"],
        "log": report.log,
        "scored_on": {"split": split, "episodes": episodes, "seed": scenario_seed},
        "wall_s_this_call": round(train_s, 1),
    }
    for which in ("best", "last"):
        row[which] = score_checkpoint(
            Path(runs_dir) / run.name / which, run.method, split, episodes, scenario_seed, workers
        )
    return row


def run_study(runs: list[StudyRun], results: Path, dataset_dir: Path, runs_dir: Path, **kwargs) -> list[dict]:
    """Train and score every run not yet in ``results`` (a JSON list), saving after each one."""
    log = ResultsLog(results, lambda row: row["name"])
    for run in runs:
        if run.name in log:
            continue
        with log.entry(run.name) as row:
            row |= train_and_score(run, dataset_dir, runs_dir, **kwargs) | {"machine": machine_description()}
        print(
            f"{run.name}: best {row['best']['SuR']:.0f}% / {row['best']['AHF']:.2f} N, "
            f"last {row['last']['SuR']:.0f}% / {row['last']['AHF']:.2f} N, {row['train_seconds']:.0f} s",
            flush=True,
        )
    return log.rows


def seed_summary(rows: list[dict], which: str = "best") -> pd.DataFrame:
    """Per (method, variant): the mean, min and max across training seeds of each scored metric."""
    flat = pd.DataFrame(
        [
            {
                "method": r["method"],
                "variant": r["variant"],
                "seed": r["seed"],
                **{k: r[which][k] for k in SCORED_METRICS},
                "train_seconds": r["train_seconds"],
            }
            for r in rows
        ]
    )
    grouped = flat.groupby(["method", "variant"])
    out = grouped[list(SCORED_METRICS) + ["train_seconds"]].agg(["mean", "min", "max"])
    out.insert(0, ("seeds", ""), grouped.size())
    return out


def _short(commit: str) -> str:
    return commit[:12] + ("-dirty" if commit.endswith("-dirty") else "")


def _cell(scores: dict, key: str) -> str:
    low, high = scores[f"{key}_ci"]
    if key == "SuR":
        return f"{scores[key]:.0f}% [{low:.0f}, {high:.0f}]"  # SuR is in percent
    return f"{scores[key]:.2f} [{low:.2f}, {high:.2f}]"


def study_markdown(rows: list[dict]) -> str:
    """The study as markdown: one line per run (selected and last checkpoint), then the seed spread."""
    lines = [
        "Training-seed study (`benchmarks/seed_study.py`): each run scored on "
        + ", ".join(
            sorted(
                {
                    f"{r['scored_on']['episodes']} {r['scored_on']['split']} scenarios (base seed "
                    f"{r['scored_on']['seed']})"
                    for r in rows
                }
            )
        )
        + "; brackets: 95% scenario-bootstrap intervals.",
        "",
        "| run | commit | train s | steps | selected epoch | best SuR | best AHF (N) | last SuR | last AHF (N) "
        "| val-rollout AHF by epoch (N) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        curve = " ".join(f"{e['rollout_AHF']:.1f}" for e in r["log"] if "rollout_AHF" in e)
        lines.append(
            f"| {r['name']} | `{_short(r['commit'])}` | {r['train_seconds']:.0f} | {r['steps']} "
            f"| {r['selected_epoch']} "
            f"| {_cell(r['best'], 'SuR')} | {_cell(r['best'], 'AHF')} | {_cell(r['last'], 'SuR')} "
            f"| {_cell(r['last'], 'AHF')} | {curve} |"
        )
    for which in ("best", "last"):
        summary = seed_summary(rows, which)
        lines += ["", f"Across training seeds, `{which}/` checkpoint (mean, min, max):", ""]
        lines.append("| method | variant | seeds | SuR | AHF (N) | MHF (N) | train s |")
        lines.append("|---|---|---|---|---|---|---|")
        for (method, variant), s in summary.iterrows():
            sur = f"{s[('SuR', 'mean')]:.0f}% ({s[('SuR', 'min')]:.0f}-{s[('SuR', 'max')]:.0f})"
            cells = [f"{s[(k, 'mean')]:.2f} ({s[(k, 'min')]:.2f}-{s[(k, 'max')]:.2f})" for k in ("AHF", "MHF")]
            lines.append(
                f"| {method} | {variant} | {int(s[('seeds', '')])} | {sur} | {' | '.join(cells)} "
                f"| {s[('train_seconds', 'mean')]:.0f} |"
            )
    return "\n".join(lines) + "\n"


def main(
    artifacts: Path,
    results: Path,
    *,
    runs: Sequence[str],
    variant: str = "cpu",
    tag: str = "",
    epochs: int | None = None,
    profile: str = "quick",
    split: str = "test_unseen",
    episodes: int = 40,
) -> str:
    """``benchmarks/seed_study.py``: the ``METHOD:SEED[,SEED...]`` ``runs`` of ``variant`` trained on
    ``profile``'s training set (generated where missing) and scored on ``episodes`` scenarios of ``split``,
    into ``results``; the markdown beside it is rewritten and returned."""
    dataset = default_dataset_dir(artifacts, profile)
    generate(GenerateConfig(split="train", out=dataset, profile=profile, workers=2))
    study = study_runs(list(runs), variant, tag, epochs)
    rows = run_study(
        study,
        results,
        dataset,
        profile_dir(artifacts, profile) / "seed_study",
        profile=profile,
        split=split,
        episodes=episodes,
    )
    text = study_markdown(rows)
    write_text_atomic(results.with_suffix(".md"), text)
    return text

"""The Table 2 protocol on the real-proxy domain: which models, trained on what, tested where.

The paper (Sec. 5, real world) trains See-Hear-Feel and SafeDiff V+T on 110 real demonstrations,
and SafeDiff V+T pre-trained on simulation and fine-tuned on 20% of the real ones; it tests each on
the seen door, on two unseen doors and on the seen door under the impulsive disturbance, 10 trials
per cell. We run the same rows on the real-proxy domain (``safediff_core.sim.domains.REAL_PROXY``), the
disturbance being the default push (notebook 05's lean on the arm, ``sim.disturbance.DEFAULT_KIND``), and
add rows the paper does not have: simulation models with **no** real-proxy data (V+T, and
Haptic-ACT, our strongest learned model in simulation), which measure how large the shift is (the
zero-shot drop against the same model on the main simulator's ``test_seen``) and how much of it
fine-tuning recovers.

Our "Sim 100%" is the main simulator's ``train`` split at the profile's size (the model notebooks
02-04 train), not the paper's 700 simulated demonstrations of its lab scene: the pre-trained model
is the one our Table 1 evaluates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate_many
from safediff_core.shipping import pick_shipped
from safediff_core.sim.disturbance import DEFAULT_KIND
from safediff_core.sim.domains import SHIFT_GROUPS
from safediff_core.studies.table1 import benchmark_table
from safediff_core.task.methods import METHOD_LABELS, SHORT_LABELS
from safediff_core.task.profiles import Profile
from safediff_core.task.regime import Regime
from safediff_core.training import train_for_profile
from safediff_core.training.real_proxy import RECIPES, training_data


@dataclass(frozen=True)
class Cell:
    """One test condition of Table 2."""

    name: str
    split: str
    disturbance: bool


CELLS: tuple[Cell, ...] = (
    Cell("seen", "proxy_seen", False),
    Cell("unseen", "proxy_unseen", False),
    Cell("seen + disturbance", "proxy_seen", True),
)


ZERO_SHOT = tuple(r for r in RECIPES if r.fraction == 0.0)
FINE_TUNED_OF = {"safediff_sim": "safediff_sim_real20", "haptic_act_sim": "haptic_act_sim_real20"}
"""Each zero-shot simulation model's 20% fine-tuned version: the recovery it achieves is measured."""
PAPER_TRAINING = {"Real-proxy 100%": "Real 100%", "Sim 100% + Real-proxy 20%": "Sim 100% + Real 20%"}
"""Our training-set names -> the paper's, to put its rows beside ours."""
TABLE2_METRICS = ("SuR", "AHF", "MHF", "SaR95@10", "SaR80@10", "SaR95@15", "SaR80@15")


def recipe_runs(
    proxy_dataset: Path,
    sim_runs: dict[str, Path],
    artifacts_dir: Path,
    profile: str,
    seed: int = 0,
    use_pretrained: bool = True,
) -> dict[str, Path]:
    """Every recipe's run folder: a zero-shot row is its simulation model (``sim_runs``) as it is; a
    trained row is the shipped model of that recipe (``use_pretrained``) or trained here."""
    runs = {}
    for recipe in RECIPES:
        data = training_data(recipe, proxy_dataset, sim_runs.get(recipe.method))
        if data is None:
            runs[recipe.key] = sim_runs[recipe.method]
            continue
        shipped = pick_shipped(profile, recipe.key, seed, use_pretrained)
        runs[recipe.key] = shipped or train_for_profile(data, artifacts_dir, profile, recipe.method, seed=seed)
    return runs


def table2(traces: dict[tuple[str, str], pd.DataFrame], resamples: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Long table: one row per (recipe, cell, metric) with value and 95% bootstrap interval over trials."""
    labels = {r.key: r for r in RECIPES}
    long = benchmark_table(traces, resamples, seed, names=("recipe", "cell"), metrics=TABLE2_METRICS)
    long.insert(1, "method", [labels[k].method if k in labels else k for k in long["recipe"]])
    long.insert(2, "training", [labels[k].training if k in labels else "" for k in long["recipe"]])
    return long


BASE_COLUMN = "proxy door, main-simulator settings"


def shift_and_recovery(ablation: pd.DataFrame, in_domain: dict[str, dict[str, float]]) -> pd.DataFrame:
    """The acceptance numbers, per zero-shot simulation model, all on the same real-proxy seen-door
    trials (the ablation's, :func:`shift_ablation`): the **drop** from the proxy door under the main
    simulator's settings ("none") to the whole real-proxy domain ("all"), whether it is clear of the
    intervals, and what 20% fine-tuning recovers of it (the fine-tuned model under "all").

    The same door on both sides is the point: comparing with the main simulator's ``test_seen`` (its
    other doors; ``in_domain[recipe key]``, kept as a column for context) mixes the shift with how
    hard the proxy door is. Recovery = (zero-shot - fine-tuned) / drop for AHF (lower is better) and
    the mirror for SuR; NaN where there is no drop to recover."""
    value = ablation.set_index(["recipe", "condition", "metric"])
    none, everything = ABLATION_CONDITIONS[0][0], ABLATION_CONDITIONS[-1][0]
    rows = []
    for recipe in ZERO_SHOT:
        tuned_key = FINE_TUNED_OF.get(recipe.key)
        for metric, lower_is_better in (("AHF", True), ("SuR", False)):
            base, zero = value.loc[(recipe.key, none, metric)], value.loc[(recipe.key, everything, metric)]
            has_tuned = (tuned_key, everything, metric) in value.index
            tuned = float(value.loc[(tuned_key, everything, metric), "value"]) if has_tuned else float("nan")
            sign = 1.0 if lower_is_better else -1.0
            drop = sign * (zero["value"] - base["value"])
            clear = zero["low"] > base["high"] if lower_is_better else zero["high"] < base["low"]
            gain = sign * (zero["value"] - tuned)
            rows.append(
                {
                    "model": recipe.method,
                    "metric": metric,
                    "main simulator (test_seen, other doors)": float(in_domain[recipe.key][metric]),
                    BASE_COLUMN: float(base["value"]),
                    "real-proxy zero-shot": float(zero["value"]),
                    "real-proxy fine-tuned (20%)": tuned,
                    "drop": float(drop),
                    "drop clear of the intervals": bool(drop > 0 and clear),
                    "recovered": float(gain),
                    "recovered share": float(gain / drop) if drop > 0 and has_tuned else float("nan"),
                }
            )
    return pd.DataFrame(rows)


REFERENCES = ("oracle", "admittance")
"""Non-learned planners run on the same cells as references (no camera, no training)."""


def model_label(key: str, short: bool = False) -> str:
    """Readable name of a recipe key or a reference method; ``short``: for a plot's ticks
    ("SafeDiff V+T · sim + real 20%")."""
    recipes = {r.key: r for r in RECIPES}
    if key not in recipes:
        return SHORT_LABELS.get(key, key) if short else f"reference: {METHOD_LABELS.get(key, key)}"
    recipe = recipes[key]
    if not short:
        return f"{METHOD_LABELS[recipe.method]} · {recipe.training}"
    if recipe.fraction == 0.0:
        training = "sim only"
    elif recipe.pretrained:
        training = f"sim + real {recipe.fraction:.0%}"
    else:
        training = f"real {recipe.fraction:.0%}"
    return f"{SHORT_LABELS[recipe.method]} · {training}"


def as_benchmark_long(long: pd.DataFrame) -> pd.DataFrame:
    """The Table 2 long table in Table 1's layout (``method`` = recipe, ``split`` = cell), for its plots."""
    return long.drop(columns=["method", "training"]).rename(columns={"recipe": "method", "cell": "split"})


def table2_wide(long: pd.DataFrame) -> pd.DataFrame:
    """``value [low, high]`` per (cell, model), the Table 2 columns."""
    from safediff_core.studies.table1 import wide_with_intervals

    wide = wide_with_intervals(as_benchmark_long(long)).rename(columns={"split": "cell"})
    wide.insert(1, "model", wide.pop("method").map(model_label))
    return wide[["cell", "model", *[m for m in TABLE2_METRICS if m in wide.columns]]]


def _recovery_words(ahf: pd.Series) -> str:
    """What the 20% fine-tuning won back, in words: a share only of a drop clear of the intervals
    (a share of a drop within the noise, 486% say, reads as a result it is not)."""
    if np.isfinite(ahf["recovered share"]) and ahf["drop clear of the intervals"]:
        return f", {100 * ahf['recovered share']:.0f}% of the AHF drop recovered."
    if ahf["drop"] > 0:
        return (
            f", {ahf['recovered']:.2f} N below the zero-shot model; the drop was within the intervals, "
            "so no share of it is given."
        )
    return f" (AHF change {ahf['recovered']:.2f} N; there was no drop to recover)."


def table2_reading(long: pd.DataFrame, recovery: pd.DataFrame, proxy_demos: int) -> list[str]:
    """The written reading of Table 2: each claim with our numbers and the paper's, generated."""
    value = long.set_index(["recipe", "cell", "metric"])

    def ci(key: str, cell: str, metric: str = "AHF") -> str:
        row = value.loc[(key, cell, metric)]
        return f"{row['value']:.2f} [{row['low']:.2f}, {row['high']:.2f}]"

    def point(key: str, cell: str, metric: str = "AHF") -> float:
        return float(value.loc[(key, cell, metric), "value"])

    rows = recovery.set_index(["model", "metric"])
    tuned = int(round(0.2 * proxy_demos))
    lines = []
    for recipe in ZERO_SHOT:
        ahf, sur = rows.loc[(recipe.method, "AHF")], rows.loc[(recipe.method, "SuR")]
        verdict = (
            "a clear loss"
            if ahf["drop clear of the intervals"] or sur["drop clear of the intervals"]
            else ("a loss within the intervals" if ahf["drop"] > 0 or sur["drop"] > 0 else "no loss")
        )
        line = (
            f"**The shift, {recipe.method}.** On the same seen-door trials, the simulation model goes from AHF "
            f"{ahf[BASE_COLUMN]:.2f} N / SuR {sur[BASE_COLUMN]:.0f}% "
            f"under the main simulator's settings to {ahf['real-proxy zero-shot']:.2f} N / "
            f"{sur['real-proxy zero-shot']:.0f}% in the real-proxy domain: {verdict}."
        )
        if recipe.key in FINE_TUNED_OF and np.isfinite(ahf["real-proxy fine-tuned (20%)"]):
            line += (
                f" Fine-tuned on 20% ({tuned} demonstrations): {ahf['real-proxy fine-tuned (20%)']:.2f} N / "
                f"{sur['real-proxy fine-tuned (20%)']:.0f}%" + _recovery_words(ahf)
            )
        lines.append(line)
    for claim, (a, b, cell, paper) in {
        "Pre-training helps (fine-tuned V+T vs V+T on real-proxy 100%)": (
            "safediff_sim_real20",
            "safediff_real",
            "seen",
            "3.76 vs 4.74",
        ),
        "V+T beats See-Hear-Feel, both on real-proxy 100%, seen door": (
            "safediff_real",
            "shf_real",
            "seen",
            "4.74 vs 9.04",
        ),
        "... and on the unseen doors": ("safediff_real", "shf_real", "unseen", "6.56 vs 10.79"),
        "... and under the disturbance": ("safediff_real", "shf_real", "seen + disturbance", "6.25 vs 18.80"),
    }.items():
        verdict = "holds" if point(a, cell) < point(b, cell) else "does not hold"
        lines.append(
            f"**{claim}:** AHF {ci(a, cell)} vs {ci(b, cell)} N, the claim **{verdict}** here (the paper: {paper} N)."
        )
    lines.append(
        f"References on the same trials (seen door): the oracle {ci('oracle', 'seen')} N, the admittance planner "
        f"{ci('admittance', 'seen')} N."
    )
    return lines


ABLATION_CONDITIONS: tuple[tuple[str, tuple[str, ...] | None], ...] = (
    ("none (main simulator on the proxy door)", ()),
    *((group, (group,)) for group in SHIFT_GROUPS),
    ("all (the real-proxy domain)", None),
)
"""The per-shift ablation: (condition name, ``Regime.shifts``). Every condition runs the real-proxy
seen door's trials; only the listed shift groups of the real-proxy domain are applied."""


def shift_ablation(traces: dict[tuple[str, str], pd.DataFrame], resamples: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Long table of the ablation: one row per (recipe, condition, metric) with a 95% bootstrap interval,
    and each condition's change against "none" (positive = worse: more AHF, less SuR)."""
    long = benchmark_table(traces, resamples, seed, names=("recipe", "condition"), metrics=("SuR", "AHF", "MHF"))
    base = long[long["condition"] == ABLATION_CONDITIONS[0][0]].set_index(["recipe", "metric"])["value"]
    reference = base.reindex(list(zip(long["recipe"], long["metric"], strict=True))).to_numpy()
    sign = np.where(long["metric"] == "SuR", -1.0, 1.0)
    return long.assign(worse_than_none=sign * (long["value"].to_numpy() - reference))


def table2_cell_jobs(
    runs: dict[str, Path], profile: Profile, seed: int, eval_dir: Path
) -> dict[tuple[str, str], tuple[EvalConfig, Path]]:
    """Every evaluation of Table 2, ``(model key, cell name): (config, folder)``: every recipe's model
    (``runs``: recipe key -> run folder) and the references in every cell, ``profile.proxy_trials``
    trials each."""
    models = [*((r.key, r.method, runs[r.key] / "best") for r in RECIPES), *((m, m, None) for m in REFERENCES)]
    jobs = {}
    for cell in CELLS:
        for key, method, checkpoint in models:
            config = EvalConfig(
                method=method,
                split=cell.split,
                episodes=profile.proxy_trials,
                seed=seed,
                regime=Regime(disturbance=DEFAULT_KIND if cell.disturbance else None),
                workers=profile.workers,
                batch=profile.eval_batch,
                checkpoint=str(checkpoint) if checkpoint else None,
            )
            folder = Path(eval_dir) / f"06-{key}-{cell.split}{'-disturbed' if cell.disturbance else ''}"
            jobs[key, cell.name] = (config, folder)
    return jobs


def evaluate_table2_cells(
    runs: dict[str, Path], profile: Profile, seed: int, eval_dir: Path
) -> dict[tuple[str, str], pd.DataFrame]:
    """The traces of :func:`table2_cell_jobs`, by (model key, cell name), on one pool of workers. Each
    evaluation is kept under ``eval_dir`` and reused when its configuration is unchanged."""
    traces = {}
    jobs = table2_cell_jobs(runs, profile, seed, eval_dir)
    for (key, cell), (metrics, traces[key, cell]) in evaluate_many(jobs, desc="Table 2").items():
        if metrics.get("errors"):
            print(f"{key} / {cell}: {len(metrics['errors'])} trial(s) failed to run")
    return traces


def evaluate_shift_ablation(
    runs: dict[str, Path], profile: Profile, seed: int, eval_dir: Path
) -> tuple[dict[str, dict], dict[tuple[str, str], pd.DataFrame]]:
    """The per-shift ablation's evaluations: each zero-shot model on the main simulator's seen doors
    (the in-domain reference; notebooks 03-04's evaluations, reused) and on the proxy's seen door
    under every condition of :data:`ABLATION_CONDITIONS`, its fine-tuned model under all shifts.
    Returns (in-domain metrics by recipe key, ablation traces by (recipe key, condition))."""
    methods = {r.key: r.method for r in RECIPES}
    jobs = {}
    for recipe in ZERO_SHOT:
        config = EvalConfig(
            method=recipe.method,
            split="test_seen",
            episodes=profile.eval_episodes,
            seed=seed,
            workers=profile.workers,
            batch=profile.eval_batch,
            checkpoint=str(runs[recipe.key] / "best"),
        )
        jobs["home", recipe.key] = (config, Path(eval_dir) / f"{recipe.method}-test_seen")
    everything = ABLATION_CONDITIONS[-1]
    conditions = {r.key: ABLATION_CONDITIONS for r in ZERO_SHOT} | {
        FINE_TUNED_OF[r.key]: (everything,) for r in ZERO_SHOT
    }
    for key, wanted in conditions.items():
        for condition, shifts in wanted:
            config = EvalConfig(
                method=methods[key],
                split="proxy_seen",
                episodes=profile.ablation_trials,
                seed=seed,
                workers=profile.workers,
                batch=profile.eval_batch,
                checkpoint=str(runs[key] / "best"),
                regime=Regime(shifts=shifts),
            )
            name = "all" if shifts is None else "+".join(shifts).replace(" ", "_") or "none"
            jobs["ablation", key, condition] = (config, Path(eval_dir) / f"06-ablation-{key}-{name}")
    results = evaluate_many(jobs, desc="shift ablation")
    home = {job[1]: metrics for job, (metrics, _) in results.items() if job[0] == "home"}
    traces = {job[1:]: trace for job, (_, trace) in results.items() if job[0] == "ablation"}
    return home, traces

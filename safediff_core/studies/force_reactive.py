"""The paper's two questions asked again, on labels a force-using learner can imitate.

SafeDiff V and V+T trained on the force-reactive demonstrator's demonstrations under the default lean
(``data.demonstrator.DEMONSTRATORS["reactive"]``: the oracle's plan plus a relief that is a fixed law of
the state and the force window, gated in ``studies.reactive_gate``), with today's recipe and budget,
then evaluated calm and under the lean, V+T also with its force history replaced (the training mean,
another training episode's): if V+T's lead is its force's, its ablated twins fall back to V.

Every cell is one row of a results log (``utils.results_log``; resumable, each row stamped with the
commit before its work): (labels, selection, method, force, training seed, condition, split, base seed)
and the scores with 95 % scenario-bootstrap intervals, both readings of the success rule under the lean.
Selection runs on ``val``; a confirmation on ``test_unseen`` names a base seed no earlier choice has seen.

**The one choice made on ``val``** (written before it ran): where ``best/`` is chosen, calm (today's
recipe) or on rollouts under the lean (the regime the second question evaluates in). The selection whose
V+T reaches the higher SuR (b) under the lean on ``val`` is kept, the lower lean AHF breaking a tie; both
are reported. Everything else is today's recipe and budget.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from tqdm.auto import tqdm

from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate_once
from safediff_core.paths import eval_dir
from safediff_core.studies.table1 import interval_scores
from safediff_core.task.profiles import get_profile
from safediff_core.task.regime import CALM, LEAN, Regime
from safediff_core.utils.results_log import ResultsLog

CONDITIONS: dict[str, Regime] = {"calm": CALM, "lean": LEAN}
SELECTIONS: dict[str, Regime | None] = {"calm": None, "lean": LEAN}
"""Where the trainings' validation rollouts choose ``best/``: calm (today's recipe) or under the lean."""
REPORTED = ("SuR", "AHF", "MHF")
LEARNERS = ("safediff_v", "safediff")


def reactive_dataset(artifacts_dir: Path, profile: str, regime: Regime = LEAN) -> Path:
    """The force-reactive demonstrator's training set of ``profile`` in ``regime`` (the calm set's
    scenarios), in a dataset folder named by its fingerprint, generated if missing."""
    from safediff_core.data.generate import fingerprinted_config, generate

    config = fingerprinted_config(
        artifacts_dir, profile, "dataset-reactive", split="train", demonstrator="reactive", regime=regime
    )
    generate(config, progress=False)
    return config.out


def reactive_runs(
    artifacts_dir: Path,
    profile: str,
    seed: int,
    selection: str = "calm",
    methods: tuple[str, ...] = LEARNERS,
    epochs: int | None = None,
) -> dict[str, Path]:
    """V and V+T trained with ``profile``'s recipe on :func:`reactive_dataset`, ``best/`` chosen on
    validation rollouts of :data:`SELECTIONS`' ``selection``; ``epochs``: longer than the recipe (a run
    already complete is reused)."""
    from safediff_core.training.runs import train_for_profile

    data = reactive_dataset(artifacts_dir, profile)
    recipe = {"rollout_regime": SELECTIONS[selection], "epochs": epochs}
    return {m: train_for_profile(data, artifacts_dir, profile, m, seed=seed, progress=False, **recipe) for m in methods}


def _key(row: Mapping) -> tuple:
    return (
        row["labels"], row["selection"], row.get("epochs"), row["method"], row["force_ablation"],
        row["train_seed"], row["condition"], row["split"], row["scenario_seed"],
    )  # fmt: skip


def evaluate_runs(
    results: Path,
    artifacts_dir: Path,
    profile: str,
    runs: Mapping[str, Path],
    labels: str,
    selection: str,
    train_seed: int,
    split: str = "val",
    episodes: int = 40,
    scenario_seed: int = 0,
    ablations: tuple[str, ...] = ("mean", "other"),
    epochs: int | None = None,
) -> list[dict]:
    """Every run of ``runs`` (method -> run) calm and under the lean on ``episodes`` scenarios of
    ``split`` (base ``scenario_seed``), and each run of a method that reads force with each of
    ``ablations``; one row each in the ``results`` log, never redone. ``epochs``: the runs trained longer
    than the recipe (recorded; ``None``: the recipe's)."""
    from safediff_core.task.methods import get_method

    log = ResultsLog(results, _key)
    workers = get_profile(profile).workers
    cells = [
        (method, run, ablation, condition)
        for method, run in runs.items()
        for ablation in (None, *(ablations if get_method(method).reads_force else ()))
        for condition in CONDITIONS
    ]
    for method, run, ablation, condition in tqdm(cells, desc=f"force-reactive study ({labels})", leave=False):
        row = {"labels": labels, "selection": selection, "method": method, "force_ablation": ablation}
        row |= {"train_seed": train_seed, "condition": condition, "split": split, "scenario_seed": scenario_seed}
        row |= {"epochs": epochs} if epochs is not None else {}
        if _key(row) in log:
            continue
        with log.entry(_key(row)) as entry:
            config = EvalConfig(
                method, split, episodes, seed=scenario_seed, regime=CONDITIONS[condition], workers=workers,
                batch=20, checkpoint=str(Path(run) / "best"), force_ablation=ablation,
            )  # fmt: skip
            name = f"reactive-{labels}-{selection}-{method}-{ablation or 'measured'}-s{train_seed}-{condition}-{split}"
            name += f"-e{epochs}" if epochs is not None else ""
            _, traces = evaluate_once(config, eval_dir(artifacts_dir, profile) / f"{name}-{scenario_seed}", False)
            scores = interval_scores(traces, REPORTED, strict_success=condition != "calm")
            entry |= row | {"episodes": episodes, "run": Path(run).name} | scores
    return log.rows


def study_markdown(rows: list[dict], sensitivity: list[dict] = ()) -> str:
    """One table per (split, base seed, labels, selection): a row per method, force and training seed,
    calm and lean cells of SuR [CI] / AHF [CI] (under the lean SuR is reading (b), (a) beside it)."""
    import pandas as pd

    from safediff_core.studies.table1 import interval_cell
    from safediff_core.task.methods import method_label

    table = pd.DataFrame(rows)
    lines = [
        "# The force-reactive study: V and V+T on labels a force-using learner can imitate",
        "",
        "Rows of `benchmarks/results/force_reactive.json` (`studies.force_reactive`, one per cell, each with",
        "the commit of its code). Under the lean SuR is reading (b), each push's first tick exempt; (a) counts",
        "every state.",
    ]
    if "epochs" not in table:
        table["epochs"] = None
    table["epochs"] = [f"{int(e)}" if e == e and e is not None else "recipe's" for e in table["epochs"]]
    groups = table.groupby(["split", "scenario_seed", "labels", "selection", "epochs"], sort=False)
    for (split, scenario_seed, labels, selection, epochs), group in groups:
        lines += [
            "",
            f"## `{split}` (base seed {scenario_seed}), {labels} labels, `best/` selected {selection}, {epochs} epochs",
            "",
            "| method | force | training seed | calm SuR | calm AHF | lean SuR (b) | lean SuR (a) | lean AHF |",
            "|---|---|---|---|---|---|---|---|",
        ]
        keys = ["method", "force_ablation", "train_seed"]
        for (method, ablation, seed), cells in group.groupby(keys, sort=False, dropna=False):
            by = cells.set_index("condition")
            calm = by.loc["calm"] if "calm" in by.index else None
            lean = by.loc["lean"] if "lean" in by.index else None
            row = [method_label(method), ablation if isinstance(ablation, str) else "measured", str(int(seed))]
            row += [interval_cell(calm, k, d) if calm is not None else "" for k, d in (("SuR", 0), ("AHF", 2))]
            row += [interval_cell(lean, k, d) if lean is not None else "" for k, d in (("SuR", 0), ("SuR_a", 0))]
            row += [interval_cell(lean, "AHF", 2) if lean is not None else ""]
            lines.append("| " + " | ".join(row) + " |")
    if sensitivity:
        lines += [
            "",
            "## Force sensitivity along each planner's own calm closed loop (`studies.force_use`)",
            "",
            "mm the first planned state moves per N added to every reading of the force history (median",
            "[quartiles]); the labels' relief law moves it by the last column for the same shift across the arc.",
            "",
            "| planner | selection | epochs | training seed | split | plans | across the arc | vertical | law |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in sensitivity:
            cells = [r["method"], r["selection"], str(r.get("epochs", "recipe's")), str(r["train_seed"]), r["split"]]
            cells.append(str(r["plans"]))
            for axis in ("radial", "vertical"):
                q = r[axis]
                cells.append(f"{q['median_mm_per_n']:+.3f} [{q['q1']:+.3f}, {q['q3']:+.3f}]")
            cells.append(f"{r['law_mm_per_n_constant_shift']:+.3f}")
            lines.append("| " + " | ".join(cells) + " |")
    commits = sorted({r["commit"][:12] for r in [*rows, *sensitivity]})
    lines += ["", f"Commits: {', '.join(commits)}."]
    return "\n".join(lines) + "\n"


def _sensitivity_key(row: Mapping) -> tuple:
    return (row["labels"], row["selection"], row.get("epochs"), row["method"], row["train_seed"], row["split"])


def log_sensitivity(
    results: Path,
    run: Path,
    labels: str,
    selection: str,
    train_seed: int,
    method: str = "safediff",
    epochs: int | None = None,
    split: str = "val",
    episodes: int = 8,
) -> list[dict]:
    """The force sensitivity (``studies.force_use``: mm the first planned state moves per newton added to
    the force history, across the arc and vertically) of ``run``'s planner along its own calm closed loop
    on ``episodes`` scenarios of ``split``, and of its DDIM teacher where it is a student; one row each
    in the ``results`` log, beside the slope the labels' relief law gives a constant shift of force."""
    from safediff_core.data.demonstrator import DEMONSTRATORS
    from safediff_core.studies.force_use import force_sensitivity
    from safediff_core.training.runs import teacher_checkpoint

    log = ResultsLog(results, _sensitivity_key)
    law = DEMONSTRATORS["reactive"]
    constant_shift = -1e3 * law.gain * sum((1 - law.leak) ** k for k in range(8)) / law.stiffness_n_m
    teacher = teacher_checkpoint(Path(run) / "best")
    planners = {method: Path(run) / "best"} | ({f"{method} (teacher)": teacher} if teacher is not None else {})
    for name, checkpoint in planners.items():
        row = {"labels": labels, "selection": selection, "method": name, "train_seed": train_seed, "split": split}
        row |= {"epochs": epochs} if epochs is not None else {}
        if _sensitivity_key(row) in log:
            continue
        with log.entry(_sensitivity_key(row)) as entry:
            measured = force_sensitivity(checkpoint, split=split, episodes=episodes)
            entry |= row | {"run": Path(run).name, "law_mm_per_n_constant_shift": constant_shift} | measured
    return log.rows

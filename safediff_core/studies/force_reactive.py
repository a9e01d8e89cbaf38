"""The paper's two questions asked again, on labels a force-using learner can imitate.

SafeDiff V and V+T trained on the force-reactive demonstrator's demonstrations under the default lean
(``policies.demonstrators.DEMONSTRATORS["reactive"]``: the oracle's plan plus a relief that is a fixed law of
the state and the force window, gated in ``studies.reactive_gate``), with today's recipe and budget,
then evaluated calm and under the lean, V+T also with its force history replaced (the training mean,
another training episode's): if V+T's lead is its force's, its ablated twins fall back to V.

Every cell is one row of a results log (``utils.results_log``; resumable, each row stamped with the
commit before its work): (labels, selection, method, force, training seed, condition, split, base seed)
and the scores with 95 % scenario-bootstrap intervals, both readings of the success rule under the lean.
Selection runs on ``val``; a confirmation on ``test_unseen`` runs only as :class:`Confirmation` declared
it, in a committed record written before its first cell: the split, a base seed that no row of the
study has used, the scenarios, the training seeds, the labels, the selection and the epochs.

**The one choice made on ``val``** (written before it ran): where ``best/`` is chosen, calm (today's
recipe) or on rollouts under the lean (the regime the second question evaluates in). The selection whose
V+T reaches the higher SuR (b) under the lean on ``val`` is kept, the lower lean AHF breaking a tie; both
are reported. Everything else is today's recipe and budget.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from tqdm.auto import tqdm

from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate_once
from safediff_core.paths import eval_dir
from safediff_core.studies.table1 import interval_scores
from safediff_core.task.profiles import get_profile
from safediff_core.task.regime import CALM, LEAN, Regime
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import declare
from safediff_core.utils.results_log import ResultsLog, read_rows

CONDITIONS: dict[str, Regime] = {"calm": CALM, "lean": LEAN}
"""The second question's conditions: does the relief the labels teach answer a push on the arm?"""
Q1_CONDITIONS: dict[str, Regime] = {
    "execute4": Regime(execute=4),
    "execute8": Regime(execute=8),
    "grasp-40": Regime(grasp_shift_m=-0.04),
    "grasp+40": Regime(grasp_shift_m=0.04),
}
"""The first question's, calm (written before any was measured): does the relief teach a planner to
correct its own plan errors? Executing 4 or 8 planned states before the next plan lets the plan's error
grow along the chunk, and the impedance turns it into force; a grasp 40 mm along the handle, either way,
puts the tool on an arc whose radius is 40 mm off the handle's, which the 64 px camera barely shows and
the force across the arc does. None of them is in the training set (one state per plan, the handle's
centre), so a planner that corrects them does it from the force, as the relief law would."""
QUESTIONS: dict[str, dict[str, Regime]] = {"q2": CONDITIONS, "q1": Q1_CONDITIONS}
SELECTIONS: dict[str, Regime | None] = {"calm": None, "lean": LEAN}
"""Where the trainings' validation rollouts choose ``best/``: calm (today's recipe) or under the lean."""
REPORTED = ("SuR", "AHF", "MHF")
LEARNERS = ("safediff_v", "safediff")


@dataclass(frozen=True)
class Confirmation:
    """A confirmation run, declared in a committed record before its first cell (:meth:`declare`), so
    that what it measures cannot be chosen after seeing it. Every cell it runs must match (:meth:`check`)."""

    split: str
    scenario_seed: int
    episodes: int
    train_seeds: tuple[int, ...]
    labels: tuple[str, ...]
    selection: str
    epochs: int | None
    methods: tuple[str, ...] = LEARNERS
    note: str = ""
    """Why these settings, written with the declaration."""

    def __post_init__(self) -> None:
        if self.split == "val":
            raise ConfigError("a confirmation runs on a test split; `val` is where choices are made")
        if self.selection not in SELECTIONS:
            raise ConfigError(f"unknown selection {self.selection!r}: choose one of {', '.join(SELECTIONS)}")

    def declare(self, path: Path, results: list[dict]) -> dict:
        """Write the declaration to ``path`` (with the commit and time), refusing a base seed that a row
        of ``results`` (the study's log) has used on this split, or a different declaration already there."""
        seen = {r["scenario_seed"] for r in results if r["split"] == self.split}
        if self.scenario_seed in seen:
            raise ConfigError(
                f"base seed {self.scenario_seed} of {self.split} has been used by the study's rows already "
                f"({sorted(seen)}): declare one no earlier choice has seen"
            )
        return declare(path, asdict(self), "declares another confirmation: it stands as committed")

    @classmethod
    def read(cls, path: Path) -> Confirmation:
        """The declaration committed at ``path``; a clear error where there is none."""
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"no confirmation is declared at {path}: declare it (and commit it) before the run")
        record = json.loads(path.read_text())
        fields = {k: record[k] for k in cls.__dataclass_fields__}
        for name in ("train_seeds", "labels", "methods"):
            fields[name] = tuple(fields[name])
        return cls(**fields)

    def covers(self, row: Mapping, labels: str) -> bool:
        """Whether a row of the study's logs is one of this confirmation's cells for ``labels``' trainings
        (its split, base seed, selection and epochs)."""
        return (
            row["split"] == self.split and row.get("scenario_seed", 0) == self.scenario_seed
            and row["labels"] == labels and row["selection"] == self.selection and row.get("epochs") == self.epochs
        )  # fmt: skip

    def check(self, split: str, scenario_seed: int, episodes: int, selection: str, epochs: int | None,
              labels: str, train_seed: int, methods: tuple[str, ...]) -> None:  # fmt: skip
        """Refuse, naming the first difference, a cell this declaration does not cover."""
        asked = {"split": split, "scenario_seed": scenario_seed, "episodes": episodes, "selection": selection,
                 "epochs": epochs}  # fmt: skip
        for name, value in asked.items():
            if getattr(self, name) != value:
                raise ConfigError(f"the declared confirmation has {name} {getattr(self, name)!r}, not {value!r}")
        for name, value, declared in (
            ("labels", labels, self.labels),
            ("training seeds", train_seed, self.train_seeds),
        ):
            if value not in declared:
                raise ConfigError(f"the declared confirmation's {name} are {declared}, not {value!r}")
        if not set(methods) <= set(self.methods):
            raise ConfigError(f"the declared confirmation's methods are {self.methods}, not {methods}")


def labelled_dataset(artifacts_dir: Path, profile: str, demonstrator: str = "reactive", regime: Regime = LEAN) -> Path:
    """``demonstrator``'s training set of ``profile`` in ``regime`` (the calm set's scenarios, so the
    demonstrators' sets differ in their labels and what the labels made happen), in a dataset folder
    named by its fingerprint, generated if missing."""
    from safediff_core.data.generate import fingerprinted_config, generate

    config = fingerprinted_config(
        artifacts_dir, profile, f"dataset-{demonstrator}", split="train", demonstrator=demonstrator, regime=regime
    )
    generate(config, progress=False)
    return config.out


def study_runs(
    artifacts_dir: Path,
    profile: str,
    seed: int,
    selection: str = "calm",
    methods: tuple[str, ...] = LEARNERS,
    epochs: int | None = None,
    labels: str = "reactive",
) -> dict[str, Path]:
    """V and V+T trained with ``profile``'s recipe on :func:`labelled_dataset` of the ``labels``
    demonstrator, ``best/`` chosen on validation rollouts of :data:`SELECTIONS`' ``selection``;
    ``epochs``: longer than the recipe (a run already complete is reused)."""
    from safediff_core.training.runs import train_for_profile

    data = labelled_dataset(artifacts_dir, profile, labels)
    recipe = {"rollout_regime": SELECTIONS[selection], "epochs": epochs}
    return {m: train_for_profile(data, artifacts_dir, profile, m, seed=seed, progress=False, **recipe) for m in methods}


_KEY_FIELDS = (
    "labels", "selection", "epochs", "method", "force_ablation", "train_seed", "condition", "split", "scenario_seed"
)  # fmt: skip


def _key(row: Mapping) -> tuple:
    return tuple(row.get(name) for name in _KEY_FIELDS)


def eval_folder_name(row: Mapping) -> str:
    """The evaluation folder of a row (under the profile's ``eval`` folder), from its key: where its
    ``traces.parquet`` stays for later readings (:func:`lean_tick_forces`)."""
    if row["labels"] == "references":
        return f"reactive-references-{row['method']}-{row['condition']}-{row['split']}-{row['scenario_seed']}"
    name = f"reactive-{row['labels']}-{row['selection']}-{row['method']}-{row['force_ablation'] or 'measured'}"
    name += f"-s{row['train_seed']}-{row['condition']}-{row['split']}"
    name += f"-e{row['epochs']}" if row.get("epochs") is not None else ""
    return f"{name}-{row['scenario_seed']}"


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
    conditions: Mapping[str, Regime] = CONDITIONS,
) -> list[dict]:
    """Every run of ``runs`` (method -> run) in each of ``conditions`` on ``episodes`` scenarios of
    ``split`` (base ``scenario_seed``), and each run of a method that reads force with each of
    ``ablations``; one row each in the ``results`` log, never redone. ``epochs``: the runs trained longer
    than the recipe (recorded; ``None``: the recipe's). ``conditions``: name -> regime, the second
    question's (:data:`CONDITIONS`) or the first's (:data:`Q1_CONDITIONS`)."""
    from safediff_core.task.methods import get_method

    log = ResultsLog(results, _key)
    workers = get_profile(profile).workers
    cells = [
        (method, run, ablation, condition)
        for method, run in runs.items()
        for ablation in (None, *(ablations if get_method(method).reads_force else ()))
        for condition in conditions
    ]
    for method, run, ablation, condition in tqdm(cells, desc=f"force-reactive study ({labels})", leave=False):
        row = {"labels": labels, "selection": selection, "method": method, "force_ablation": ablation}
        row |= {"train_seed": train_seed, "condition": condition, "split": split, "scenario_seed": scenario_seed}
        row |= {"epochs": epochs} if epochs is not None else {}
        config = EvalConfig(
            method, split, episodes, seed=scenario_seed, regime=conditions[condition], workers=workers,
            batch=20, checkpoint=str(Path(run) / "best"), force_ablation=ablation,
        )  # fmt: skip
        _evaluate_cell(log, row, config, eval_dir(artifacts_dir, profile), {"run": Path(run).name})
    return log.rows


def _evaluate_cell(
    log: ResultsLog, row: dict, config: EvalConfig, eval_root: Path, extra: Mapping | None = None
) -> None:
    """One cell of the study: ``config`` evaluated into the row's folder under ``eval_root`` and logged
    as ``row`` with its scores (both readings of success where the regime pushes); skipped when logged
    with the same number of scenarios (refused when with another)."""
    if log.done(_key(row), episodes=config.episodes):
        return
    with log.entry(_key(row)) as entry:
        _, traces = evaluate_once(config, Path(eval_root) / eval_folder_name(row), False)
        scores = interval_scores(traces, REPORTED, strict_success=not config.regime.calm)
        entry |= row | {"episodes": config.episodes} | dict(extra or {}) | scores


def lean_tick_forces(results: Path, rows: list[dict], eval_root: Path) -> list[dict]:
    """The mean harmful force on the states a lean acts on, split by the success rule's exemption: the
    first policy tick of each push (exempt under reading b, felt before a 10 Hz planner can answer) and
    the rest (what a planner that reads force can relieve), from each lean row's saved traces (its
    evaluation folder under ``eval_root``). One row each in the ``results`` log, keyed as the study's,
    stamped with the commit that read them; rows whose traces are gone are skipped."""
    import pandas as pd

    log = ResultsLog(results, _key)
    for row in rows:
        traces = Path(eval_root) / eval_folder_name(row) / "traces.parquet"
        if row["condition"] != "lean" or _key(row) in log or not traces.exists():
            continue
        with log.entry(_key(row)) as entry:
            trace = pd.read_parquet(traces, columns=["harmful_force", "disturbed", "peak_exempt"])
            leaned = trace[trace["disturbed"]]
            exempt = leaned["peak_exempt"].astype(bool)
            entry |= {k: row[k] for k in _KEY_FIELDS if k in row} | {"episodes": row["episodes"]}
            entry |= {
                "lean_states": int(len(leaned)),
                "AHF_lean_answerable": float(leaned.loc[~exempt, "harmful_force"].mean()),
                "AHF_lean_first_tick": float(leaned.loc[exempt, "harmful_force"].mean()),
                "AHF_calm_states": float(trace.loc[~trace["disturbed"], "harmful_force"].mean()),
            }
    return log.rows


_PAIR_FIELDS = ("selection", "epochs", "method", "train_seed", "condition", "split", "scenario_seed")


def _pair_key(row: Mapping) -> tuple:
    return tuple(row.get(name) for name in _PAIR_FIELDS)


def paired_labels(results: Path, rows: list[dict], eval_root: Path, labels: str = "reactive", against: str = "oracle"):
    """The same learner trained on ``labels`` and on ``against`` (same recipe, images, selection and training
    seed), evaluated on the same scenarios: per condition, SuR (reading b) and AHF of the first minus the
    second, with 95 % intervals from one set of scenario resamples shared by both sides
    (``studies.table1.paired_differences``). One row per pair in the ``results`` log, from the rows'
    saved traces (pairs whose traces are gone are skipped); force-ablated twins are not paired."""
    import pandas as pd

    from safediff_core.studies.table1 import paired_differences

    measured = [r for r in rows if r["labels"] in (labels, against) and r["force_ablation"] is None]
    cells = {(r["labels"], _pair_key(r)): r for r in measured}
    log = ResultsLog(results, _pair_key)
    for (side, key), mine in cells.items():
        theirs = cells.get((against, key))
        if side != labels or theirs is None or key in log:
            continue
        paths = [Path(eval_root) / eval_folder_name(r) / "traces.parquet" for r in (mine, theirs)]
        if not all(path.exists() for path in paths):
            continue
        with log.entry(key) as entry:
            traces = [pd.read_parquet(path) for path in paths]
            entry |= dict(zip(_PAIR_FIELDS, key, strict=True)) | {"labels": labels, "against": against}
            entry |= {"episodes": mine["episodes"], **paired_differences(*traces)}
            entry |= {f"{k}_{side}": r[k] for side, r in ((labels, mine), (against, theirs)) for k in ("SuR", "AHF")}
    return log.rows


REFERENCES = ("oracle", "admittance", "proprio")
"""The non-learned planners evaluated on the same scenarios: the force-blind oracle (privileged: the
true arc), the admittance planner (the fair ceiling of a planner that feels force and sees no push),
and the proprioceptive rule."""


def evaluate_references(
    results: Path,
    artifacts_dir: Path,
    profile: str,
    split: str,
    episodes: int,
    scenario_seed: int,
    conditions: Mapping[str, Regime] = CONDITIONS,
    methods: tuple[str, ...] = REFERENCES,
) -> list[dict]:
    """Each of ``methods`` in each of ``conditions`` on the study's scenarios; rows of the results log
    with ``labels`` ``references`` (no training: selection ``none``, no training seed)."""
    log = ResultsLog(results, _key)
    workers = get_profile(profile).workers
    for method in methods:
        for condition in conditions:
            row = {"labels": "references", "selection": "none", "method": method, "force_ablation": None}
            row |= {"train_seed": None, "condition": condition, "split": split, "scenario_seed": scenario_seed}
            config = EvalConfig(
                method, split, episodes, seed=scenario_seed, regime=conditions[condition], workers=workers, batch=20
            )
            _evaluate_cell(log, row, config, eval_dir(artifacts_dir, profile))
    return log.rows


def study_markdown(
    rows: list[dict], sensitivity: list[dict] = (), lean_ticks: list[dict] = (), paired: list[dict] = ()
) -> str:
    """One table per (question, split, base seed, labels, selection, epochs): a row per method, force
    and training seed; for the second question calm and lean cells of SuR [CI] / AHF [CI] (under the
    lean SuR is reading (b), (a) beside it), for the first a SuR [CI] / AHF [CI] cell per condition; then
    the force sensitivity, the lean's ticks and the two labels paired (:func:`paired_labels`)."""
    import pandas as pd

    from safediff_core.studies.table1 import interval_cell
    from safediff_core.task.methods import METHODS, method_label

    table = pd.DataFrame(rows)
    lines = [
        "# The force-reactive study: V and V+T on labels a force-using learner can imitate",
        "",
        "Rows of `benchmarks/results/force_reactive.json` (`studies.force_reactive`, one per cell, each with",
        "the commit of its code). Under the lean SuR is reading (b), each push's first tick exempt; (a) counts",
        "every state. The first question's conditions are calm: `executeK` executes K planned states per plan,",
        "`grasp±40` holds the handle 40 mm off its centre.",
    ]
    if "epochs" not in table:
        table["epochs"] = None
    table["epochs"] = [f"{int(e)}" if e == e and e is not None else "recipe's" for e in table["epochs"]]
    table["question"] = ["q1" if c in Q1_CONDITIONS else "q2" for c in table["condition"]]
    keys = ["method", "force_ablation", "train_seed"]
    groups = table.groupby(["question", "split", "scenario_seed", "labels", "selection", "epochs"], sort=False)
    for (question, split, scenario_seed, labels, selection, epochs), group in groups:
        heading = (
            f"`{split}` (base seed {scenario_seed}), {labels} labels, `best/` selected {selection}, {epochs} epochs"
        )
        if labels == "references":
            heading = f"`{split}` (base seed {scenario_seed}), the references on the same scenarios"
        present = [c for c in Q1_CONDITIONS if c in set(group["condition"])]
        if question == "q1":
            lines += ["", f"## The first question, calm: {heading}", ""]
            lines += ["| method | force | training seed | " + " | ".join(present) + " |"]
            lines.append("|---|---|---|" + "---|" * len(present))
        else:
            lines += ["", f"## {heading}", ""]
            lines.append(
                "| method | force | training seed | calm SuR | calm AHF | lean SuR (b) | lean SuR (a) | lean AHF |"
            )
            lines.append("|---|---|---|---|---|---|---|---|")
        for (method, ablation, seed), cells in group.groupby(keys, sort=False, dropna=False):
            by = cells.set_index("condition")
            label = method_label(method) + (" (privileged)" if method in METHODS and METHODS[method].privileged else "")
            row = [
                label,
                ablation if isinstance(ablation, str) else "measured",
                "" if seed is None or seed != seed else str(int(seed)),
            ]
            if question == "q1":
                row += [
                    f"{interval_cell(by.loc[c], 'SuR', 0)} / {interval_cell(by.loc[c], 'AHF', 2)}"
                    if c in by.index else "" for c in present
                ]  # fmt: skip
            else:
                calm = by.loc["calm"] if "calm" in by.index else None
                lean = by.loc["lean"] if "lean" in by.index else None
                row += [interval_cell(calm, k, d) if calm is not None else "" for k, d in (("SuR", 0), ("AHF", 2))]
                row += [interval_cell(lean, k, d) if lean is not None else "" for k, d in (("SuR", 0), ("SuR_a", 0))]
                row += [interval_cell(lean, "AHF", 2) if lean is not None else ""]
            lines.append("| " + " | ".join(row) + " |")
    if sensitivity:
        lines += [
            "",
            "## Force sensitivity along each planner's own calm closed loop (`studies.force_use`)",
            "",
            "mm the first planned state moves per N added across the arc to every reading of the force history",
            "(median [quartiles]), vertically, and across the arc along the lean's own signatures (`lean held`:",
            "the readings it still acts on, a rise; `lean released`: one tick after it ends, the rise and its",
            "decay); each `law` column: what the force-reactive labels' relief law gives the same force",
            "(the oracle's labels follow no law of the window).",
            "",
            "| planner | labels | selection | epochs | training seed | split (base seed) | plans | across the arc "
            "| law | vertical | lean held | law | lean released | law |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in sensitivity:
            cells = [r["method"], r.get("labels", "reactive"), r["selection"], str(r.get("epochs", "recipe's"))]
            cells.append(str(r["train_seed"]))
            cells += [f"{r['split']} ({r.get('scenario_seed', 0)})", str(r["plans"])]
            columns = [
                ("radial", "constant_shift"), ("vertical", None),
                ("radial_lean_held", "lean_held"), ("radial_lean_released", "lean_released"),
            ]  # fmt: skip
            for column, law in columns:
                q = r.get(column)
                cells.append(f"{q['median_mm_per_n']:+.3f} [{q['q1']:+.3f}, {q['q3']:+.3f}]" if q else "not probed")
                if law is not None:
                    value = r.get(f"law_mm_per_n_{law}")
                    cells.append(f"{value:+.3f}" if value is not None else "")
            lines.append("| " + " | ".join(cells) + " |")
    if lean_ticks:
        lines += [
            "",
            "## Harmful force on the states the lean acts on (`lean_tick_forces`, from each row's traces)",
            "",
            "Mean harmful force (N) on each push's first policy tick (exempt under reading b: felt before a",
            "10 Hz planner can answer), on the rest of the push (what a planner reading force can relieve), and",
            "between pushes.",
            "",
            "| split (base seed) | labels | method | force | training seed | lean states | first tick "
            "| rest of the push "
            "| between pushes |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in lean_ticks:
            seed = "" if r.get("train_seed") is None else str(r["train_seed"])
            cells = [f"{r['split']} ({r['scenario_seed']})", r["labels"], method_label(r["method"])]
            cells += [r["force_ablation"] or "measured", seed, str(r["lean_states"])]
            cells += [f"{r[k]:.2f}" for k in ("AHF_lean_first_tick", "AHF_lean_answerable", "AHF_calm_states")]
            lines.append("| " + " | ".join(cells) + " |")
    if paired:
        lines += [
            "",
            "## The force-reactive labels against the oracle's, paired (`paired_labels`, from each row's traces)",
            "",
            "The same learner, recipe, images, selection and training seed on the same scenarios, trained on the",
            "force-reactive labels minus trained on the oracle's: SuR points (reading b under the lean) and AHF N,",
            "95 % intervals from scenario resamples shared by both sides.",
            "",
            "| split (base seed) | method | training seed | condition | SuR reactive / oracle | dSuR "
            "| AHF reactive / oracle | dAHF |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in paired:
            cells = [
                f"{r['split']} ({r['scenario_seed']})",
                method_label(r["method"]),
                str(r["train_seed"]),
                r["condition"],
            ]
            cells += [f"{r['SuR_reactive']:.1f} / {r['SuR_oracle']:.1f}", interval_cell(r, "dSuR", 1)]
            cells += [f"{r['AHF_reactive']:.2f} / {r['AHF_oracle']:.2f}", interval_cell(r, "dAHF", 2)]
            lines.append("| " + " | ".join(cells) + " |")
    commits = sorted({r["commit"][:12] for r in [*rows, *sensitivity, *lean_ticks, *paired]})
    lines += ["", f"Commits: {', '.join(commits)}."]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Targets:
    """The bars the confirmation is read against, fixed before it ran (the principal issue's)."""

    lean_sur: float = 45.0
    """V+T's SuR (reading b) under the lean: the force-blind oracle's 29.3 % of the seed table plus 15."""
    lead_points: float = 20.0
    """V+T ahead of V under the lean, in every training seed."""
    twin_points: float = 5.0
    twin_n: float = 1.0
    """Each force-ablated twin back within this of V (SuR points, AHF N) under the lean."""
    slope_mm_per_n: float = 0.1
    slope_fraction: float = 0.5
    """V+T's first planned state against the force across the arc: at least this far, and at least this
    fraction of the labels' own slope, under the constant shift and the lean's signature alike."""
    calm_points: float = 3.0
    calm_n: float = 0.3
    """Calm, V+T on the force-reactive labels against V+T on the oracle's (same recipe and images, paired on
    the same scenarios): no more than this many SuR points lower and N of AHF higher, in every seed."""


def confirmation_verdicts(
    rows: list[dict],
    sensitivity: list[dict],
    confirmation: Confirmation,
    label_slope: float,
    targets: Targets = Targets(),
    paired: list[dict] = (),
) -> list[dict]:
    """Each target of :class:`Targets` read off the confirmation's rows (its split, base seed, selection
    and epochs; the ``reactive`` labels): one dict per claim with ``claim``, ``holds`` (``None`` while
    a training seed's cells are missing) and ``evidence``. ``label_slope``: the labels' slope against
    the newest cross-arc reading (mm/N, the gate's); ``paired``: :func:`paired_labels`' rows, for the
    calm comparison with the oracle's labels (read only where given)."""
    mine = [r for r in rows if confirmation.covers(r, "reactive") and r["condition"] == "lean"]
    cell = {(r["method"], r["force_ablation"], r["train_seed"]): r for r in mine}
    seeds = [s for s in confirmation.train_seeds if ("safediff", None, s) in cell and ("safediff_v", None, s) in cell]
    complete = len(seeds) == len(confirmation.train_seeds)
    verdicts = []

    def claim(text: str, values: list[bool], evidence: str, every_seed_ran: bool = complete) -> None:
        holds = all(values) if every_seed_ran or not all(values) else None
        verdicts.append({"claim": text, "holds": holds, "evidence": evidence})

    vt = {s: cell["safediff", None, s] for s in seeds}
    v = {s: cell["safediff_v", None, s] for s in seeds}
    claim(
        f"V+T reaches SuR >= {targets.lean_sur:g} % (b) under the lean in every training seed",
        [vt[s]["SuR"] >= targets.lean_sur for s in seeds],
        ", ".join(f"seed {s}: {vt[s]['SuR']:.1f} %" for s in seeds),
    )
    claim(
        f"V+T is ahead of V by >= {targets.lead_points:g} points under the lean in every seed",
        [vt[s]["SuR"] - v[s]["SuR"] >= targets.lead_points for s in seeds],
        ", ".join(f"seed {s}: {vt[s]['SuR']:.1f} against {v[s]['SuR']:.1f}" for s in seeds),
    )
    twins = [(s, a, cell["safediff", a, s]) for s in seeds for a in ("mean", "other") if ("safediff", a, s) in cell]
    claim(
        f"each force-ablated twin falls back to within {targets.twin_points:g} points and {targets.twin_n:g} N of V",
        [abs(t["SuR"] - v[s]["SuR"]) <= targets.twin_points and abs(t["AHF"] - v[s]["AHF"]) <= targets.twin_n
         for s, _, t in twins],
        ", ".join(f"seed {s} {a}: {t['SuR']:.1f} % / {t['AHF']:.2f} N (V {v[s]['SuR']:.1f} % / {v[s]['AHF']:.2f} N)"
                  for s, a, t in twins),
    )  # fmt: skip
    probes = [r for r in sensitivity if r["method"] == "safediff" and confirmation.covers(r, "reactive")]
    bar = -max(targets.slope_mm_per_n, targets.slope_fraction * abs(label_slope))
    slopes = [
        (r["train_seed"], k, r[k]["median_mm_per_n"]) for r in probes for k in ("radial", "radial_lean_held") if k in r
    ]
    claim(
        f"V+T's plan moves against the force across the arc by >= {targets.slope_mm_per_n:g} mm/N and half the "
        f"labels' {label_slope:+.3f} ({bar:+.3f}), under the constant shift and the lean held",
        [value <= bar for _, _, value in slopes] if slopes else [False],
        ", ".join(f"seed {s} {k.replace('radial_', '').replace('radial', 'constant')}: {x:+.3f}" for s, k, x in slopes),
    )
    if paired:
        calm = {
            r["train_seed"]: r
            for r in paired
            if r["method"] == "safediff" and r["condition"] == "calm" and confirmation.covers(r, "reactive")
        }
        claim(
            f"calm, V+T on the force-reactive labels is within -{targets.calm_points:g} points and "
            f"+{targets.calm_n:g} N of V+T on the oracle's (paired), in every seed",
            [calm[s]["dSuR"] >= -targets.calm_points and calm[s]["dAHF"] <= targets.calm_n for s in sorted(calm)],
            ", ".join(
                f"seed {s}: {calm[s]['dSuR']:+.1f} points, {calm[s]['dAHF']:+.2f} N [{calm[s]['dAHF_ci'][0]:+.2f}, "
                f"{calm[s]['dAHF_ci'][1]:+.2f}]"
                for s in sorted(calm)
            ),
            every_seed_ran=all(s in calm for s in confirmation.train_seeds),
        )
    return verdicts


def first_question_summary(rows: list[dict], confirmation: Confirmation, labels: str = "reactive"):
    """The first question's cells of ``confirmation`` (its split and base seed, ``labels``' trainings) as
    a table: per condition and planner (method, force), the training seeds run and the mean SuR and AHF
    over them, and per condition V's AHF minus V+T's (positive: V+T lower) and SuR gap; empty where no
    cell has run."""
    import pandas as pd

    mine = pd.DataFrame([r for r in rows if r["condition"] in Q1_CONDITIONS and confirmation.covers(r, labels)])
    if mine.empty:
        return mine
    mine["force"] = mine["force_ablation"].fillna("measured")
    table = mine.groupby(["condition", "method", "force"], sort=False).agg(
        seeds=("train_seed", "nunique"), SuR=("SuR", "mean"), AHF=("AHF", "mean")
    )
    measured = table.xs("measured", level="force")
    gaps = pd.DataFrame(
        {
            "AHF: V minus V+T (N)": measured["AHF"].xs("safediff_v", level="method")
            - measured["AHF"].xs("safediff", level="method"),
            "SuR: V+T minus V (points)": measured["SuR"].xs("safediff", level="method")
            - measured["SuR"].xs("safediff_v", level="method"),
        }
    )
    return table.reset_index().merge(gaps.reset_index(), on="condition", how="left")


def verdicts_markdown(verdicts: list[dict]) -> str:
    """The verdicts as a list a reader scans: met, not met, or open (cells still to run)."""
    mark = {True: "**met**", False: "**not met**", None: "open (cells still to run)"}
    return "\n".join(f"- {v['claim']}: {mark[v['holds']]}. {v['evidence']}." for v in verdicts) + "\n"


def _sensitivity_key(row: Mapping) -> tuple:
    return (
        row["labels"], row["selection"], row.get("epochs"), row["method"], row["train_seed"], row["split"],
        row.get("scenario_seed", 0),
    )  # fmt: skip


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
    scenario_seed: int = 0,
) -> list[dict]:
    """The force sensitivity (``studies.force_use``: mm the first planned state moves per newton added to
    the force history, across the arc and vertically, and across the arc along the lean's own signatures)
    of ``run``'s planner along its own calm closed loop on ``episodes`` scenarios of ``split`` (base
    ``scenario_seed``), and of its DDIM teacher where it is a student; one row each in the ``results``
    log, beside the slope the labels' relief law gives each profile of force."""
    import numpy as np

    from safediff_core.policies.demonstrators import DEMONSTRATORS
    from safediff_core.studies.force_use import force_sensitivity, lean_signatures
    from safediff_core.training.runs import teacher_checkpoint

    log = ResultsLog(results, _sensitivity_key)
    law = DEMONSTRATORS["reactive"]
    env = LEAN.env_config(split, render=False)
    profiles = lean_signatures(env.force_history, env.control_hz, env.disturbance)
    laws = {"law_mm_per_n_constant_shift": law.slope_mm_per_n(np.ones(env.force_history))}
    laws |= {f"law_mm_per_n_{name}": law.slope_mm_per_n(weights) for name, weights in profiles.items()}
    teacher = teacher_checkpoint(Path(run) / "best")
    planners = {method: Path(run) / "best"} | ({f"{method} (teacher)": teacher} if teacher is not None else {})
    for name, checkpoint in planners.items():
        row = {"labels": labels, "selection": selection, "method": name, "train_seed": train_seed, "split": split}
        row |= {"scenario_seed": scenario_seed} | ({"epochs": epochs} if epochs is not None else {})
        if _sensitivity_key(row) in log:
            continue
        with log.entry(_sensitivity_key(row)) as entry:
            measured = force_sensitivity(
                checkpoint, split=split, episodes=episodes, seed=scenario_seed, profiles=profiles
            )
            entry |= row | {"run": Path(run).name} | laws | measured
    return log.rows


def main(
    artifacts: Path,
    results: Path,
    *,
    split: str = "val",
    scenario_seed: int = 0,
    episodes: int = 40,
    seeds: Sequence[int] = (0,),
    selection: str = "calm",
    epochs: int | None = None,
    methods: Sequence[str] = LEARNERS,
    labels: Sequence[str] = ("reactive",),
    question: str = "q2",
    declare: bool = False,
    references: bool = False,
    lean_ticks: bool = False,
    paired: bool = False,
    note: str = "",
) -> str:
    """``benchmarks/force_reactive.py``: one of four jobs on the study's results log ``results`` (and the
    logs beside it: V+T's force sensitivity ``<stem>_sensitivity.json``, the lean's ticks
    ``<stem>_lean_ticks.json``), then its markdown rewritten and returned.

    ``declare``: write the confirmation these options describe (``<stem>_confirmation.json``, the first
    question's ``<stem>_q1_confirmation.json``) and return it; ``references``: the non-learned planners on
    the same scenarios (nothing trained or chosen); ``lean_ticks``: read the lean rows' saved traces
    (nothing evaluated again); ``paired``: the two labels' models paired on those traces
    (:func:`paired_labels`, ``<stem>_paired.json``); otherwise train where missing and evaluate every cell,
    on a test split only as declared."""
    sensitivity_log = beside(results, "_sensitivity")
    question_suffix = "" if question == "q2" else f"_{question}"
    declaration = beside(results, f"{question_suffix}_confirmation")
    if declare:
        confirmation = Confirmation(
            split, scenario_seed, episodes, tuple(seeds), tuple(labels), selection, epochs, tuple(methods), note
        )
        return json.dumps(confirmation.declare(declaration, read_rows(results)), indent=2)
    if (lean_ticks or paired) and not results.exists():
        raise ConfigError(f"{results} does not exist: --lean-ticks and --paired read the rows of a study that has run")
    if paired:
        paired_labels(beside(results, "_paired"), read_rows(results), eval_dir(artifacts, "quick"))
    elif lean_ticks:
        lean_tick_forces(beside(results, "_lean_ticks"), read_rows(results), eval_dir(artifacts, "quick"))
    elif references:
        evaluate_references(results, artifacts, "quick", split, episodes, scenario_seed, QUESTIONS[question])
    else:
        confirmation = Confirmation.read(declaration) if split != "val" else None
        for label in labels:
            for seed in seeds:
                if confirmation is not None:
                    confirmation.check(split, scenario_seed, episodes, selection, epochs, label, seed, tuple(methods))
                runs = study_runs(artifacts, "quick", seed, selection, tuple(methods), epochs, label)
                evaluate_runs(
                    results, artifacts, "quick", runs, label, selection, seed, split=split, episodes=episodes,
                    scenario_seed=scenario_seed, epochs=epochs, conditions=QUESTIONS[question],
                )  # fmt: skip
                if "safediff" in runs:
                    log_sensitivity(
                        sensitivity_log, runs["safediff"], label, selection, seed, epochs=epochs, split=split,
                        scenario_seed=scenario_seed,
                    )  # fmt: skip
                write_study_markdown(results)  # a long run's tables are current after each training seed
    return write_study_markdown(results)


def beside(results: Path, suffix: str) -> Path:
    """The log kept beside the results log ``results``: ``<stem><suffix>.json``."""
    return results.with_name(f"{results.stem}{suffix}.json")


def write_study_markdown(results: Path) -> str:
    """Rewrite ``results``' markdown (``.md`` beside it) from the study's three logs; return it."""
    logs = [read_rows(beside(results, suffix)) for suffix in ("_sensitivity", "_lean_ticks", "_paired")]
    text = study_markdown(read_rows(results), *logs)
    write_text_atomic(results.with_suffix(".md"), text)
    return text

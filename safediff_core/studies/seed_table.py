"""Table 1 over training seeds: every method on both test splits, each learned one trained from several seeds.

One training run of a learned method is one draw: two seeds of the same recipe can differ by several
success points, so a claim that rests on one run may be luck. :func:`run_seed_table` trains every
learned method from each of the profile's :attr:`~safediff_core.task.profiles.Profile.train_seeds`
(the notebooks' recipe and run folders, so a finished training is never redone), evaluates each
selected checkpoint on the same scenarios of both test splits, and the non-learned references once
(they have no training seed). Rows are kept in a JSON file, saved after each evaluation, so an
interrupted table resumes with what it lacks. :func:`seed_table_summary` gives the mean and the
range across seeds; :func:`seed_table_markdown` writes both with the paper's numbers beside them.

The same table runs under a disturbance (``SeedTableConfig.disturbance_kind``: notebook 05's, over
three training seeds), optionally with V+T's force ablated beside each of its seeds
(``force_ablations``): its rows then carry the success rate under both readings of the success rule.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from safediff_core.data.generate import ensure_dataset
from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate_once
from safediff_core.paths import ProjectPaths, eval_dir
from safediff_core.studies.paper_tables import paper_table1
from safediff_core.studies.table1 import interval_scores
from safediff_core.task.methods import METHOD_LABELS, get_method, learned_methods, reference_methods
from safediff_core.task.profiles import get_profile
from safediff_core.task.regime import Regime
from safediff_core.task.splits import TEST_SPLITS, get_split
from safediff_core.training.recipes import train_config_for_profile
from safediff_core.training.runs import read_train_log, run_dir_for, run_is_complete, train_for_profile
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.executor import DaskExecutor
from safediff_core.utils.inputs import reach_scheduler
from safediff_core.utils.provenance import machine_description
from safediff_core.utils.results_log import ResultsLog


def seed_table_path(profile: str, results_dir: Path | None = None, disturbance_kind: str | None = None) -> Path:
    """Where ``benchmarks/seed_table.py`` keeps a profile's table (committed, with each row's commit and
    machine): ``results_dir``, else the project's ``benchmarks/results``; a disturbed table's name ends
    in its kind."""
    name = f"seed_table_{profile}" + (f"_{disturbance_kind}" if disturbance_kind else "")
    return Path(results_dir or ProjectPaths.find().benchmark_results) / f"{name}.json"


REPORTED = ("SuR", "AHF", "MHF", "SaR95@5", "SaR80@10")
"""The metrics of the seed table (a subset of Table 1's columns)."""


@dataclass(frozen=True)
class SeedTableConfig:
    """What one seed table runs: ``profile`` sizes the data, training and scenario sets; ``seeds``
    (default: the profile's training seeds) are the training seeds of every learned method; every
    method is scored on ``episodes`` scenarios (default: the profile's) of each of ``splits``, base seed
    ``scenario_seed``, under the periodic push ``disturbance_kind`` (``None``: calm); each V+T seed is
    also scored with its force replaced as each of ``force_ablations`` says."""

    profile: str = "full"
    methods: tuple[str, ...] = field(default_factory=lambda: reference_methods() + learned_methods())
    seeds: tuple[int, ...] | None = None
    episodes: int | None = None
    scenario_seed: int = 0
    splits: tuple[str, ...] = TEST_SPLITS
    disturbance_kind: str | None = None
    force_ablations: tuple[str, ...] = ()
    ablated: tuple[str, ...] = ("safediff",)
    """The methods scored again with each of ``force_ablations``: each must read the force history
    (``MethodRecord.reads_force``). The default is the paper's tactile ablation, SafeDiff V+T's."""

    def __post_init__(self) -> None:
        from safediff_core.policies.force_ablation import FORCE_ABLATIONS
        from safediff_core.sim.disturbance import DISTURBANCE_KINDS

        for method in self.methods:
            get_method(method)  # an unknown name in one line, before any training
        for split in self.splits:
            get_split(split)
        if self.disturbance_kind is not None and self.disturbance_kind not in DISTURBANCE_KINDS:
            raise ConfigError(f"SeedTableConfig.disturbance_kind must be one of {', '.join(DISTURBANCE_KINDS)}")
        blind = [m for m in self.ablated if not get_method(m).reads_force]
        if blind:
            raise ConfigError(f"SeedTableConfig.ablated: {blind} read no force history, so there is none to replace")
        bad = [a for a in self.force_ablations if a not in FORCE_ABLATIONS]
        if bad:
            raise ConfigError(
                f"SeedTableConfig.force_ablations: unknown {bad}; choose from {', '.join(FORCE_ABLATIONS)}"
            )

    @property
    def training_seeds(self) -> tuple[int, ...]:
        return self.seeds if self.seeds is not None else get_profile(self.profile).train_seeds

    @property
    def scenarios(self) -> int:
        return self.episodes if self.episodes is not None else get_profile(self.profile).eval_episodes

    def units(self) -> list[tuple[str, int | None, str | None]]:
        """(method, training seed, force ablation) in run order; ``None`` for a method without training
        and for the measured force."""
        return [
            (method, seed, ablation)
            for method in self.methods
            for seed in (self.training_seeds if method in learned_methods() else (None,))
            for ablation in ((None, *self.force_ablations) if method in self.ablated else (None,))
        ]


def committed_seed_table(
    profile: str = "full", results_dir: Path | None = None, disturbance_kind: str | None = None
) -> list[dict] | None:
    """The rows of the committed seed table at ``profile``, calm or under ``disturbance_kind`` (``None``
    if none was committed): what a notebook shows instead of re-running the study, which takes over an
    hour and a half on 2 cores."""
    path = seed_table_path(profile, results_dir, disturbance_kind)
    return json.loads(path.read_text()) if path.exists() else None


def row_key(method: str, seed: int | None, split: str, force_ablation: str | None = None) -> str:
    name = method + (f"-force_{force_ablation}" if force_ablation else "")
    return f"{name}-s{seed}-{split}" if seed is not None else f"{name}-{split}"


def variant_label(method: str, force_ablation: str | None = None) -> str:
    """A row's method label, with its force ablation where it has one."""
    return METHOD_LABELS[method] + (f" (force: {force_ablation})" if force_ablation else "")


@dataclass(frozen=True)
class TrainingTask:
    """One training run of the seed table, as a cluster worker runs it (paths on the shared filesystem)."""

    data: Path
    artifacts_dir: Path
    profile: str
    method: str
    seed: int


def _train_on_worker(_state: None, task: TrainingTask) -> str:
    return str(
        train_for_profile(task.data, task.artifacts_dir, task.profile, task.method, seed=task.seed, progress=False)
    )


def _train_on_cluster(
    config: SeedTableConfig, artifacts_dir: Path, done: ResultsLog, scheduler: str, progress: bool
) -> set[tuple[str, int]]:
    """Every training the table still lacks, at once on the cluster's workers, each claiming the
    recipe's thread count (so it gives the weights it gives locally); finished runs are reused.
    Returns the (method, seed) pairs it trained."""
    missing = {
        (method, seed)
        for method, seed, ablation in config.units()
        if seed is not None and not all(row_key(method, seed, split, ablation) in done for split in config.splits)
    }
    if not missing:
        return set()
    data = ensure_dataset(artifacts_dir, config.profile, progress=progress)
    tasks = [
        TrainingTask(data, artifacts_dir, config.profile, method, seed)
        for method, seed in sorted(missing)
        if not run_is_complete(
            run_dir_for(artifacts_dir, config.profile, method, data, seed), config.profile, seed=seed
        )
    ]
    bar = tqdm(total=len(tasks), desc="seed table: trainings on the cluster", disable=not progress)
    with DaskExecutor(scheduler) as executor:
        outcomes = executor.map(
            _train_on_worker,
            tasks,
            threads=train_config_for_profile(config.profile).threads,
            on_done=lambda _: bar.update(),
        )
    bar.close()
    lost = [f"{t.method} seed {t.seed}" for t, o in zip(tasks, outcomes, strict=True) if o.crashed is not None]
    if lost:
        raise RuntimeError(f"the workers training {', '.join(lost)} died; run the table again to resume")
    return {(t.method, t.seed) for t in tasks}


def run_seed_table(
    config: SeedTableConfig,
    artifacts_dir: Path,
    results: Path,
    progress: bool = True,
    scheduler: str | None = None,
    workers: int | None = None,
) -> list[dict]:
    """Train, evaluate and record every (method, seed, split) of ``config`` missing from ``results``.

    Each row holds the scores with their 95% scenario-bootstrap intervals, the training's own
    seconds (from its log), the seconds this call spent on it, the commit, the machine and where the
    evaluation ran. Evaluations use ``workers`` local processes (default: the profile's). With
    ``scheduler`` (``tcp://HOST:PORT``) the missing trainings run side by side on that Dask cluster's
    workers, then every evaluation's scenarios; ``artifacts_dir`` must then be a path every worker
    sees (a shared filesystem). The rows are the same either way, and a table begun on the cluster is
    finished locally, or the other way round, from what ``results`` and the run folders hold.
    """
    artifacts_dir = Path(artifacts_dir)
    done = ResultsLog(results, lambda row: row["key"])
    trained_here = _train_on_cluster(config, artifacts_dir, done, scheduler, progress) if scheduler else set()
    data = None
    for method, seed, ablation in tqdm(config.units(), desc="seed table", disable=not progress):
        if all(row_key(method, seed, split, ablation) in done for split in config.splits):
            continue
        start = time.perf_counter()
        run = None
        if seed is not None:
            data = data or ensure_dataset(artifacts_dir, config.profile, progress=progress)
            run_dir = run_dir_for(artifacts_dir, config.profile, method, data, seed)
            trained_before = run_is_complete(run_dir, config.profile, seed=seed) and (method, seed) not in trained_here
            run = train_for_profile(data, artifacts_dir, config.profile, method, seed=seed, progress=progress)
        # a run trained on the cluster beside the others has no wall time of its own
        train_s = None if (method, seed) in trained_here else time.perf_counter() - start
        for split in config.splits:
            key = row_key(method, seed, split, ablation)
            if key in done:
                continue
            with done.entry(key) as row:
                eval_start = time.perf_counter()
                row |= _evaluated(
                    config, method, seed, split, ablation, run, artifacts_dir, workers, scheduler, progress
                )
                row["eval_seconds"] = round(time.perf_counter() - eval_start, 1)
                if run is not None:
                    log = read_train_log(run)
                    row.update(
                        run=run.name,
                        train_seconds=round(float(log["seconds"].iloc[-1]), 1),
                        trained_in_this_call=not trained_before,
                        train_wall_s_this_call=_wall_share(train_s, split == config.splits[0]),
                    )
    return done.rows


def _evaluated(
    config: SeedTableConfig,
    method: str,
    seed: int | None,
    split: str,
    ablation: str | None,
    run: Path | None,
    artifacts_dir: Path,
    workers: int | None,
    scheduler: str | None,
    progress: bool,
) -> dict:
    """One evaluation of the table: the row's identity, its scores with intervals, where it ran (the
    results log stamps the commit, the caller the times and the training's record)."""
    profile = get_profile(config.profile)
    key = row_key(method, seed, split, ablation)
    eval_config = EvalConfig(
        method,
        split,
        config.scenarios,
        seed=config.scenario_seed,
        workers=workers or profile.workers,
        scheduler=scheduler,
        batch=profile.eval_batch,
        checkpoint=str(run / "best") if run is not None else None,
        regime=Regime(disturbance=config.disturbance_kind),
        force_ablation=ablation,
    )
    kind = f"{config.disturbance_kind}-" if config.disturbance_kind else ""
    metrics, traces = evaluate_once(
        eval_config, eval_dir(artifacts_dir, config.profile) / f"seeds-{kind}{key}", progress
    )
    row = {
        "key": key,
        "method": method,
        "seed": seed,
        "split": split,
        "profile": config.profile,
        "episodes": config.scenarios,
        "scenario_seed": config.scenario_seed,
        "failed_episodes": len(metrics.get("errors", {})),
        **interval_scores(traces, REPORTED, strict_success=config.disturbance_kind is not None),
        "machine": machine_description(),
        "ran_on": metrics.get("ran_on"),
    }
    if config.disturbance_kind:
        row.update(disturbance_kind=config.disturbance_kind)
    if ablation:
        row.update(force_ablation=ablation)
    return row


def _wall_share(train_s: float | None, first_split: bool) -> float | None:
    """A training's wall time on its first split's row (0 on the others, so the rows sum to the call's
    time); ``None`` for a run trained on the cluster beside others, whose wall time is not its own."""
    return None if train_s is None else round(train_s, 1) if first_split else 0.0


def _reported(rows: list[dict]) -> list[str]:
    return [*REPORTED, *(["SuR_a"] if rows and all("SuR_a" in r for r in rows) else [])]


def seed_table_summary(rows: list[dict]) -> pd.DataFrame:
    """One row per (split, method, force ablation; the index's ``method`` is the method's key with
    ``:ablation`` appended where it has one): the number of training seeds and, per reported metric,
    the mean, min and max across them (a non-learned method: one row, min = max = mean)."""
    flat = pd.DataFrame(rows)
    ablation = flat["force_ablation"] if "force_ablation" in flat else pd.Series(None, index=flat.index)
    flat["method"] = [
        m if not isinstance(a, str) else f"{m}:{a}" for m, a in zip(flat["method"], ablation, strict=True)
    ]
    grouped = flat.groupby(["split", "method"], sort=False)
    out = grouped[_reported(rows)].agg(["mean", "min", "max"])
    out.insert(0, ("seeds", ""), grouped["seed"].count())
    return out


def seed_gaps(rows: list[dict], a: str, b: str, split: str, metric: str = "SuR") -> pd.DataFrame:
    """``metric`` of ``a`` minus ``b`` on ``split`` for every training seed both have (seed i with seed i)."""
    flat = pd.DataFrame(rows)
    if "force_ablation" in flat:
        flat = flat[flat["force_ablation"].isna()]
    flat = flat[flat["split"] == split].set_index(["method", "seed"])[metric]
    seeds = sorted(set(flat.loc[a].index) & set(flat.loc[b].index))
    return pd.DataFrame(
        {"seed": seeds, a: [flat.loc[(a, s)] for s in seeds], b: [flat.loc[(b, s)] for s in seeds]}
    ).assign(gap=lambda f: f[a] - f[b])


def _mean_range(s: pd.Series, key: str, percent: bool) -> str:
    mean, low, high = s[(key, "mean")], s[(key, "min")], s[(key, "max")]
    fmt = "{:.1f}" if percent else "{:.2f}"
    if pd.isna(mean):
        return "n/a"  # a SaR without a single success to define it
    if s[("seeds", "")] <= 1:
        return fmt.format(mean)
    return f"{fmt.format(mean)} ({fmt.format(low)}-{fmt.format(high)})"


def _cell(row: dict, key: str) -> str:
    low, high = row[f"{key}_ci"]
    if pd.isna(row[key]):
        return "n/a"
    fmt = "{:.1f}" if key.startswith(("SuR", "SaR")) else "{:.2f}"
    return f"{fmt.format(row[key])} [{fmt.format(low)}, {fmt.format(high)}]"


def seed_table_markdown(rows: list[dict], wall_s: float | None = None) -> str:
    """The seed table as markdown: across seeds with the paper's numbers (calm tables only: the paper's
    Table 1 is calm), the V+T-vs-V gap per seed, then every run with its scenario-bootstrap intervals."""
    first = rows[0]
    kind = first.get("disturbance_kind")
    seeds = sorted({r["seed"] for r in rows if r["seed"] is not None})
    commits = sorted({r["commit"][:12] for r in rows})
    splits = sorted({r["split"] for r in rows})
    head = [
        f"Table 1 over training seeds (`benchmarks/seed_table.py`), profile `{first['profile']}`"
        + (
            f", **under the periodic `{kind}` disturbance** (SuR: reading (b) of the success rule, each push's "
            "first policy tick exempt from the peak; SuR (a): every state counts)"
            if kind
            else ""
        )
        + f": every method on {first['episodes']} scenarios of {', '.join(f'`{s}`' for s in splits)} "
        f"(base seed {first['scenario_seed']}), "
        f"each learned method trained from seeds {', '.join(map(str, seeds))} and scored at its selected "
        f"checkpoint. Commit(s) {', '.join(f'`{c}`' for c in commits)}; "
        f"machine: {first['machine'].get('processor')}, {first['machine'].get('cpu_count')} cores"
        + (f"; wall time of the run that completed it {wall_s / 60:.0f} min" if wall_s else "")
        + ".",
        "",
        "Across training seeds: mean (min-max); SuR and SaR in %, forces in N (a SaR counts successes "
        "only: a seed without one is left out of its mean, n/a where no seed has one)."
        + (
            ""
            if kind
            else " The paper's column is **the paper's** Table 1 (one run, 4,438-4,580 scenarios per split), "
            "for comparison only."
        ),
        "",
    ]
    paper = paper_table1().set_index(["method", "split"])
    summary = seed_table_summary(rows)
    reported = _reported(rows)
    names = {"SuR_a": "SuR (a)"}
    lines = head + [
        f"| split | method | seeds | {' | '.join(names.get(k, k) for k in reported)} |"
        + ("" if kind else " paper SuR / AHF |"),
        "|---" * (3 + len(reported) + (0 if kind else 1)) + "|",
    ]
    for (split, key), s in summary.iterrows():
        cells = [_mean_range(s, k, k.startswith(("SuR", "SaR"))) for k in reported]
        method, _, ablation = key.partition(":")
        ref = paper.loc[(method, split)] if (method, split) in paper.index and not ablation else None
        ref_cell = "" if kind else (f" {ref['SuR']:.1f} / {ref['AHF']:.2f} |" if ref is not None else " - |")
        label = variant_label(method, ablation or None)
        lines.append(f"| {split} | {label} | {int(s[('seeds', '')]) or '-'} | {' | '.join(cells)} |{ref_cell}")
    if {"safediff", "safediff_v"} <= {r["method"] for r in rows}:
        gaps = seed_gaps(rows, "safediff", "safediff_v", "test_unseen")
        ahf = seed_gaps(rows, "safediff", "safediff_v", "test_unseen", "AHF")
        paper_gap = "" if kind else " (the paper: 81.0 - 51.5 = 29.5)"
        lines += [
            "",
            f"SafeDiff V+T minus V on `test_unseen` per training seed, SuR points and AHF{paper_gap}:",
            "",
            "| seed | V+T SuR | V SuR | gap | V+T AHF | V AHF | gap (N) |",
            "|---|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {int(g.seed)} | {g.safediff:.1f} | {g.safediff_v:.1f} | {g.gap:+.1f} "
            f"| {a.safediff:.2f} | {a.safediff_v:.2f} | {a.gap:+.2f} |"
            for g, a in zip(gaps.itertuples(), ahf.itertuples(), strict=True)
        ]
    lines += [
        "",
        "Every run: value [95% scenario-bootstrap interval].",
        "",
        "| split | method | seed | SuR | AHF | MHF | SaR95@5 | failed | train s | eval s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]

    def order(r: dict) -> tuple:
        return r["split"], r["method"], r.get("force_ablation") or "", -1 if r["seed"] is None else r["seed"]

    for r in sorted(rows, key=order):
        cells = [_cell(r, k) for k in ("SuR", "AHF", "MHF", "SaR95@5")]
        train = f"{r['train_seconds']:.0f}" if "train_seconds" in r else "-"
        seed = "-" if r["seed"] is None else int(r["seed"])
        lines.append(
            f"| {r['split']} | {variant_label(r['method'], r.get('force_ablation'))} | {seed} | {' | '.join(cells)} "
            f"| {r['failed_episodes']} | {train} | {r['eval_seconds']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def main(
    artifacts: Path,
    *,
    profile: str = "full",
    results: Path | None = None,
    seeds: Sequence[int] | None = None,
    episodes: int | None = None,
    methods: Sequence[str] | None = None,
    splits: Sequence[str] | None = None,
    disturbance_kind: str | None = None,
    force_ablations: Sequence[str] = (),
    scheduler: str | None = None,
) -> tuple[Path, list[dict]]:
    """``benchmarks/seed_table.py``: :func:`run_seed_table` of the options (the profile's seeds, scenarios,
    every method and both test splits where not given) into ``results`` (default :func:`seed_table_path`),
    its markdown beside it with the wall time; returns the results path and its rows."""
    given = {"methods": methods, "splits": splits}
    config = SeedTableConfig(
        profile,
        seeds=tuple(seeds) if seeds else None,
        episodes=episodes,
        disturbance_kind=disturbance_kind,
        force_ablations=tuple(force_ablations),
        **{k: tuple(v) for k, v in given.items() if v},
    )
    if scheduler is not None:
        reach_scheduler(scheduler)
    results = results or seed_table_path(profile, disturbance_kind=disturbance_kind)
    start = time.perf_counter()
    rows = run_seed_table(config, artifacts, results, scheduler=scheduler)
    write_text_atomic(results.with_suffix(".md"), seed_table_markdown(rows, wall_s=time.perf_counter() - start))
    return results, rows

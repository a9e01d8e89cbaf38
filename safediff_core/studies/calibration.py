"""When does tactile calibration pay? Every planner along the axes where force could matter.

The question of the paper (does force calibrate a vision-guided plan?) has an answer only where the
observation without force leaves the plan wrong. Each *axis* of the study is a physical setting that
moves the task towards that regime; at each point every *variant* runs on the same ``test_unseen``
scenarios:

* the references: the force-blind oracle (true arc), the admittance planner (corrects on the measured
  force), the proprioceptive rule (robot state only), the geometric planner (noisy hinge);
* the learned planners: SafeDiff V, SafeDiff V+T, and V+T with its force replaced
  (``policies.force_ablation``: the training mean, another episode's), which separates what V+T gains
  from its force input from what it gains otherwise.

Axes (:data:`AXES`): ``execute``, the planned states executed per plan (1 = replan every 10 Hz tick,
the paper's loop; 8 = half of a 16-state plan open loop, as Diffusion Policy deploys). Between replans
the plan runs blind, so whatever the observation could not tell about the arc ahead turns into force
that only the next observation's force reading shows. ``lean_n``: a person leaning on the arm for 0.3 s
of every 0.67 s (``sim.disturbance``); the lean moves the tool off the plan, and only the state and
force of the next tick show where it is pressing. ``arm_stiffness``: the mean of the arm's impedance
stiffness in N/m (:mod:`safediff_core.sim.stiffness`); a stiffer arm turns the same plan error into more
force and shows more of it in the tool's own position, and the references follow that arm's lead
schedule. ``grasp_shift_mm``: where along the panel the fingers hold each handle, from its centre (mm,
+ away from the hinge; ``EnvConfig.grasp_shift_m``), a radius the camera cannot see while the tool
moves on the true arc.

Rows accumulate in one JSON (an interrupted run resumes, an evaluation is never redone); each row is
one (axis, value, variant, training seed) with SuR, AHF and MHF and their 95 % scenario-bootstrap
intervals. SuR is the paper's reading of the success rule (under a disturbance each push's first tick is
exempt from the peak test, ``MetricsConfig.impulse_exempt``); under a disturbance ``SuR_a`` also counts
every state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate_once
from safediff_core.paths import eval_dir
from safediff_core.sim.stiffness import PAPER_ARM_STIFFNESS
from safediff_core.studies.table1 import interval_scores
from safediff_core.task.methods import get_method
from safediff_core.task.regime import CALM, Regime
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import last_change, machine_description
from safediff_core.utils.results_log import ResultsLog, read_rows

AXES = ("execute", "lean_n", "arm_stiffness", "grasp_shift_mm")
"""The axes :func:`run_axis` knows how to set on an evaluation: ``execute`` (planned states per plan),
``lean_n`` (the sustained lean on the tool, ``sim.disturbance``'s ``tool_lean``, at that force in N,
replanning every tick), ``arm_stiffness`` (the arm's mean stiffness in N/m, replanning every tick) and
``grasp_shift_mm`` (the grasp's shift along the handle in mm, replanning every tick)."""
REPORTED = ("SuR", "AHF", "MHF")


@dataclass(frozen=True)
class Variant:
    """One row of the study: a method, its checkpoint (learned), what its force is replaced by."""

    method: str
    checkpoint: Path | None = None
    force_ablation: str | None = None
    train_seed: int | None = None

    @property
    def name(self) -> str:
        return self.method + (f" (force: {self.force_ablation})" if self.force_ablation else "")


def reference_variants(methods: tuple[str, ...] = ("oracle", "admittance", "proprio", "geometric")) -> list[Variant]:
    return [Variant(m) for m in methods]


def learned_variants(
    checkpoints: Mapping[str, Path], train_seed: int, ablations: tuple[str, ...] = ("mean", "other")
) -> list[Variant]:
    """The learned planners of ``checkpoints`` (method -> run: V and V+T), then each that reads the force
    history (``MethodRecord.reads_force``: V+T) with each force ablation."""
    variants = [Variant(m, Path(run), None, train_seed) for m, run in checkpoints.items()]
    for method, run in checkpoints.items():
        if get_method(method).reads_force:
            variants += [Variant(method, Path(run), a, train_seed) for a in ablations]
    return variants


def selected_runs(
    artifacts_dir: Path, profile: str, execute: int, seed: int, methods: tuple[str, ...] = ("safediff_v", "safediff")
) -> dict[str, Path]:
    """V and V+T trained with ``profile``'s recipe and their checkpoints selected on rollouts that execute
    ``execute`` planned states per plan (trained here unless their runs are complete)."""
    from safediff_core.data.generate import ensure_dataset
    from safediff_core.training.runs import train_for_profile

    data = ensure_dataset(artifacts_dir, profile)
    regime = Regime(execute=execute)
    return {m: train_for_profile(data, artifacts_dir, profile, m, seed=seed, rollout_regime=regime) for m in methods}


def dagger_runs(
    artifacts_dir: Path,
    profile: str,
    start_runs: Mapping[str, Path],
    execute: int,
    seed: int,
    dataset_dir: Path | None = None,
    disturbance_kind: str | None = None,
) -> dict[str, Path]:
    """Each of ``start_runs`` (method -> run) after one DAgger round in the regime of ``execute``
    planned states per plan (``studies.dagger``), on ``dataset_dir``'s demonstrations (default: the
    profile's calm ones); ``disturbance_kind``: the round's closed loop runs under that push, relabelled
    by the oracle compensating it once begun. The learner's own episodes then show what its
    demonstrations cannot: the force of a push it did not answer, with the label that answers it."""
    from safediff_core.data.generate import ensure_dataset
    from safediff_core.studies.dagger import dagger

    data = dataset_dir or ensure_dataset(artifacts_dir, profile)
    return {
        m: dagger(
            data,
            artifacts_dir,
            profile,
            m,
            run,
            rounds=1,
            seed=seed,
            regime=Regime(disturbance=disturbance_kind, execute=execute),
        )[-1]["run"]
        for m, run in start_runs.items()
    }


def rule_relabelled_runs(
    artifacts_dir: Path,
    profile: str,
    start_runs: Mapping[str, Path],
    execute: int,
    seed: int,
    rule: str = "proprio",
) -> dict[str, Path]:
    """Each of ``start_runs`` trained one DAgger-length round further on the demonstrations plus
    episodes that a non-learned ``rule`` executed in chunks of ``execute`` states, relabelled by the
    oracle (``policies.demonstrators.EXECUTOR_RULES``): the force of those chunks shows the rule's persistent
    error of the arc, and the labels are the true arc, which is what implicit calibration asks a planner
    to learn. The episodes are the ``onpolicy`` split's seen-door scenarios of base ``seed``."""
    from safediff_core.data.generate import ensure_dataset, fingerprinted_config, generate
    from safediff_core.training import TrainingData, train_for_profile

    data = ensure_dataset(artifacts_dir, profile)
    fields = {"split": "onpolicy", "seed": seed, "executor_rule": rule, "regime": Regime(execute=execute)}
    config = fingerprinted_config(artifacts_dir, profile, "dataset-onpolicy", **fields)
    generate(config, progress=False)
    runs = {}
    for method, start in start_runs.items():
        training = TrainingData(Path(data), init_from=Path(start), add=(config.split_dir,))
        runs[method] = train_for_profile(
            training, artifacts_dir, profile, method, seed=seed, progress=False, rollout_regime=Regime(execute=execute)
        )
    return runs


def _training_set(artifacts_dir: Path, profile: str, prefix: str, **fields) -> Path:
    """A training set of ``profile`` generated with ``fields`` of ``GenerateConfig``, in a dataset folder
    named by its fingerprint, generated if missing."""
    from safediff_core.data.generate import fingerprinted_config, generate

    config = fingerprinted_config(artifacts_dir, profile, prefix, split="train", **fields)
    generate(config, progress=False)
    return config.out


def _trained(
    data: Path, artifacts_dir: Path, profile: str, seed: int, methods: tuple[str, ...], **recipe
) -> dict[str, Path]:
    """Each of ``methods`` trained on ``data`` with ``profile``'s recipe and ``recipe``'s overrides (a run
    already complete is reused)."""
    from safediff_core.training.runs import train_for_profile

    return {m: train_for_profile(data, artifacts_dir, profile, m, seed=seed, progress=False, **recipe) for m in methods}


def push_dataset(artifacts_dir: Path, profile: str, kind: str = "tool_lean", size: float | None = None) -> Path:
    """The demonstrations under the periodic push ``kind`` (at ``size``, default its calibrated one)
    whose labels compensate each push once it has begun (``policies.privileged.push_compensated``): the
    same scenarios as the calm training set, in a dataset folder of its own, generated if missing."""
    regime = Regime(disturbance=kind, disturbance_size=size)
    return _training_set(artifacts_dir, profile, f"dataset-{kind}", regime=regime)


def push_trained_runs(
    artifacts_dir: Path,
    profile: str,
    seed: int,
    kind: str = "tool_lean",
    size: float | None = None,
    methods: tuple[str, ...] = ("safediff_v", "safediff"),
    epochs: int | None = None,
    select_under_push: bool = False,
) -> dict[str, Path]:
    """V and V+T trained with ``profile``'s recipe on :func:`push_dataset`. ``epochs``: train longer
    than the recipe; ``select_under_push``: pick the checkpoint on validation rollouts under the push."""
    data = push_dataset(artifacts_dir, profile, kind, size)
    recipe = {"epochs": epochs, "rollout_regime": Regime(disturbance=kind) if select_under_push else None}
    return _trained(data, artifacts_dir, profile, seed, methods, **recipe)


def arm_setting(value: float) -> float | None:
    """The ``arm_stiffness`` of an axis point: ``None`` at the paper's arm, so that point is today's task
    and its datasets, runs and evaluations are today's."""
    return None if float(value) == PAPER_ARM_STIFFNESS else float(value)


def stiffness_dataset(artifacts_dir: Path, profile: str, arm_stiffness: float | None) -> Path:
    """The demonstrations on an arm of mean stiffness ``arm_stiffness``, the demonstrator following that
    arm's lead schedule: the same scenarios as the calm training set, in a dataset folder of its own,
    generated if missing; the training set itself at the paper's arm (``None``)."""
    from safediff_core.data.generate import ensure_dataset

    if arm_stiffness is None:
        return ensure_dataset(artifacts_dir, profile, progress=False)
    return _training_set(artifacts_dir, profile, "dataset-arm", regime=Regime(arm_stiffness=arm_stiffness))


def stiffness_trained_runs(
    artifacts_dir: Path,
    profile: str,
    seed: int,
    arm_stiffness: float | None,
    methods: tuple[str, ...] = ("safediff_v", "safediff"),
) -> dict[str, Path]:
    """V and V+T trained with ``profile``'s recipe on :func:`stiffness_dataset`, each checkpoint selected
    on validation rollouts on the same arm."""
    data = stiffness_dataset(artifacts_dir, profile, arm_stiffness)
    return _trained(data, artifacts_dir, profile, seed, methods, rollout_regime=Regime(arm_stiffness=arm_stiffness))


def axis_regime(axis: str, value: float) -> Regime:
    """The regime at one point of ``axis``: an edit of the calm task (:data:`AXES`)."""
    if axis not in AXES:
        raise ValueError(f"unknown axis {axis!r}: choose one of {', '.join(AXES)}")
    if axis == "execute":
        return CALM.replace(execute=int(value))
    if axis == "lean_n":
        return CALM.replace(disturbance="tool_lean", disturbance_size=float(value))
    if axis == "arm_stiffness":
        return CALM.replace(arm_stiffness=arm_setting(value))
    return CALM.replace(grasp_shift_m=value / 1000.0)


def _config(
    axis: str, value: int, variant: Variant, episodes: int, seed: int, workers: int, scheduler: str | None = None
) -> EvalConfig:
    learned = get_method(variant.method).learned
    return EvalConfig(
        method=variant.method,
        split="test_unseen",
        episodes=episodes,
        seed=seed,
        regime=axis_regime(axis, value),
        checkpoint=str(variant.checkpoint) if variant.checkpoint is not None else None,
        workers=workers,
        scheduler=scheduler,
        batch=20 if learned else 1,
        force_ablation=variant.force_ablation,
    )


def cell_scores(traces: pd.DataFrame, disturbed: bool) -> dict:
    """SuR, AHF and MHF of one cell's traces with 95 % scenario-bootstrap intervals; ``disturbed``: also
    ``SuR_a``, every state counted (``SuR`` exempts each push's first tick)."""
    return interval_scores(traces, REPORTED, strict_success=disturbed)


def _key(row: Mapping) -> tuple:
    """What a row measured: the axis point, the planner (method, what its force is replaced by), its
    training seed and how it was trained; the variant's display name is not parsed back."""
    return (row["axis"], row["value"], row["method"], row["force_ablation"], row["train_seed"], row["training"])


def run_axis(
    axis: str,
    values: tuple[int, ...],
    variants_at: Callable[[int], list[Variant]],
    results: Path,
    eval_root: Path,
    episodes: int = 40,
    seed: int = 0,
    workers: int = 2,
    training: str = "",
    scheduler: str | None = None,
) -> list[dict]:
    """Evaluate ``variants_at(value)`` at every value of ``axis`` on ``episodes`` ``test_unseen``
    scenarios (base ``seed``); rows go to the ``results`` log (``utils.results_log``) after each
    evaluation. ``training`` names how the learned variants' checkpoints were trained (``shipped``,
    ``push4``, ...: several trainings share one results file). ``scheduler``: each evaluation's scenarios
    on that Dask cluster's workers (the trainings ``variants_at`` asks for stay on this machine)."""
    log = ResultsLog(results, _key)
    for value in tqdm(values, desc=f"calibration/{axis}"):
        for variant in variants_at(value):
            row = {"axis": axis, "value": value, "variant": variant.name, "train_seed": variant.train_seed}
            row["training"] = training if get_method(variant.method).learned else ""
            row |= {"method": variant.method, "force_ablation": variant.force_ablation}
            if log.done(_key(row), episodes=episodes, scenario_seed=seed):
                continue
            with log.entry(_key(row)) as entry:
                config = _config(axis, value, variant, episodes, seed, workers, scheduler)
                folder = f"calibration-{axis}{value}-{variant.method}-{variant.force_ablation or 'measured'}"
                if variant.train_seed is not None:
                    folder += f"-{row['training'] or 'run'}-s{variant.train_seed}"
                _, traces = evaluate_once(config, Path(eval_root) / folder, progress=False)
                entry |= row | cell_scores(traces, disturbed=not config.regime.calm)
                entry |= {"episodes": episodes, "scenario_seed": seed}
    return log.rows


def _sensitivity_key(row: Mapping) -> tuple:
    return (row["axis"], row["value"], row["training"], row["train_seed"])


def run_sensitivity(
    results: Path, checkpoint: Path, axis: str, value: int, training: str, train_seed: int, episodes: int = 4
) -> list[dict]:
    """The force sensitivity (``studies.force_use``) of the V+T ``checkpoint`` in the regime of
    ``value``, logged in ``results`` unless that (axis, value, training, seed) is there."""
    from safediff_core.studies.force_use import force_sensitivity

    log = ResultsLog(results, _sensitivity_key)
    row = {"axis": axis, "value": value, "training": training, "train_seed": train_seed}
    if _sensitivity_key(row) in log:
        return log.rows
    if axis != "execute":
        raise ValueError(f"the force sensitivity probe plans calm episodes: it has no {axis!r} axis")
    with log.entry(_sensitivity_key(row)) as entry:
        entry |= row | force_sensitivity(checkpoint, episodes=episodes, execute=value)
    return log.rows


def _cell(row: pd.Series) -> str:
    sur = f"{row['SuR']:.0f} [{row['SuR_ci'][0]:.0f}, {row['SuR_ci'][1]:.0f}]"
    if isinstance(row.get("SuR_a_ci"), list):
        sur += f" (a: {row['SuR_a']:.0f})"
    return sur + f" / {row['AHF']:.2f} [{row['AHF_ci'][0]:.2f}, {row['AHF_ci'][1]:.2f}]"


def _shipped_models(commits: pd.Series) -> str:
    """Which ``pretrained/`` the rows ran with: the commit that last changed it before each row's (the
    shipped models are replaced at a regeneration, so one label can name two sets)."""
    versions = sorted({v for c in commits.unique() if (v := last_change(c, "pretrained")) is not None})
    return f" (the models in `pretrained/` as of {', '.join(versions)})" if versions else ""


def calibration_markdown(rows: list[dict], wall_s: float | None = None, sensitivity: list[dict] = ()) -> str:
    """One table per (axis, training): a row per variant and training seed, a column per axis value,
    each cell ``SuR [95 % CI] / AHF [95 % CI]``; then V+T's force sensitivity per training and value."""
    table = pd.DataFrame(rows)
    lines = [
        "# When does tactile calibration pay?",
        "",
        f"`test_unseen` scenarios (base seed 0, the same for every variant), 95 % scenario-bootstrap intervals; "
        f"machine: {machine_description()['processor']}" + (f", {wall_s / 60:.1f} min." if wall_s else "."),
        "Each cell: SuR % [CI] / AHF N [CI]; under a disturbance SuR exempts each push's first tick from the",
        "peak (reading b) and (a: ) counts every state. Force ablations replace V+T's measured force history by the",
        "training set's mean one (`mean`) or another training episode's at the same tick (`other`).",
    ]
    for (axis, training), group in table.groupby(["axis", "training"], sort=False):
        values = sorted(group["value"].unique())
        title = f"## Axis `{axis}`" + (f", learned planners trained as `{training}`" if training else ", references")
        if training == "shipped":
            title += _shipped_models(group["commit"])
        lines += ["", title, "", "| variant | training seed | " + " | ".join(f"{axis} = {v}" for v in values) + " |"]
        lines.append("|---|---|" + "---|" * len(values))
        for (variant, train_seed), rows_of in group.groupby(["variant", "train_seed"], sort=False, dropna=False):
            by_value = rows_of.set_index("value")
            cells = [_cell(by_value.loc[v]) if v in by_value.index else "" for v in values]
            seed = "" if pd.isna(train_seed) else str(int(train_seed))
            lines.append(f"| {variant} | {seed} | " + " | ".join(cells) + " |")
    if sensitivity:
        first = sensitivity[0]
        lines += [
            "",
            "## V+T's force sensitivity in its regime (`studies.force_use`)",
            "",
            f"mm the first planned state moves per N added to the force history (median [quartiles] over the "
            f"plans of its own closed loop on a few `test_unseen` scenarios); the grasp's give is "
            f"{first['grasp_give_mm_per_n']:.3f} mm/N, undoing a plan error needs "
            f"-{first['series_compliance_mm_per_n']:.3f}.",
            "",
            "| axis | value | training | training seed | plans | radial mm/N | vertical mm/N |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in sensitivity:
            cells = [
                f"{r[a]['median_mm_per_n']:+.3f} [{r[a]['q1']:+.3f}, {r[a]['q3']:+.3f}]" for a in ("radial", "vertical")
            ]
            lines.append(
                f"| {r['axis']} | {r['value']} | {r['training']} | {r['train_seed']} | {r['plans']} | "
                + " | ".join(cells)
                + " |"
            )
    commits = sorted({r["commit"][:8] for r in [*rows, *sensitivity]})
    lines += ["", f"Commits: {', '.join(commits)}."]
    return "\n".join(lines) + "\n"


ANSWER_SUR_POINTS, ANSWER_AHF_N = 20.0, 3.0
"""V+T answers a question about force when it leads V by this many SuR points or this much AHF (the bar
of both of the paper's questions: ``studies.disturbance`` reads the second one with it)."""


def learner_gaps(rows: list[dict], axis: str, value: int) -> pd.DataFrame:
    """At one point of ``axis``, one row per (training, training seed) that has V and V+T: their SuR and
    AHF, V+T's lead over V, V+T's AHF with each force ablation, and two verdicts: ``leads`` (V+T ahead
    of V by :data:`ANSWER_SUR_POINTS` or :data:`ANSWER_AHF_N`) and ``by force`` (V+T's ablated twins
    give back at least half of its AHF lead: the lead is its force's, not its network's)."""
    flat = pd.DataFrame(rows)
    flat = flat[(flat["axis"] == axis) & (flat["value"] == value) & (flat["training"] != "")]
    out = []
    for (training, seed), group in flat.groupby(["training", "train_seed"], sort=False):
        by = group.assign(force=group["force_ablation"].fillna("measured")).set_index(["method", "force"])
        if not {("safediff", "measured"), ("safediff_v", "measured")} <= set(by.index):
            continue
        vt, v = by.loc[("safediff", "measured")], by.loc[("safediff_v", "measured")]
        row = {
            "training": training,
            "seed": int(seed),
            "V SuR": v["SuR"],
            "V+T SuR": vt["SuR"],
            "V AHF": v["AHF"],
            "V+T AHF": vt["AHF"],
            "SuR lead": vt["SuR"] - v["SuR"],
            "AHF lead (N)": v["AHF"] - vt["AHF"],
        }
        ablated = {a: by.loc[("safediff", a), "AHF"] for a in ("mean", "other") if ("safediff", a) in by.index}
        row.update({f"V+T AHF, force {a}": ahf for a, ahf in ablated.items()})
        row["leads"] = row["SuR lead"] >= ANSWER_SUR_POINTS or row["AHF lead (N)"] >= ANSWER_AHF_N
        given_back = min((ahf - vt["AHF"] for ahf in ablated.values()), default=float("nan"))
        row["by force"] = bool(row["AHF lead (N)"] > 0 and given_back >= 0.5 * row["AHF lead (N)"])
        out.append(row)
    return pd.DataFrame(out)


TRAININGS = ("shipped", "selected", "dagger", "rule", "push", "push4", "push4_dagger", "stiff")
"""How the learned planners of a study run are trained (``benchmarks/calibration_study.py --training``):
``shipped``, the shipped ``quick`` models (selected replanning every tick); ``selected``, trained with the
``quick`` recipe per training seed, each checkpoint selected on rollouts in the regime it is evaluated in;
``dagger``, those after one DAgger round in the same regime (``studies.dagger``); ``rule``, those trained as
long again on the demonstrations plus episodes the proprioceptive rule executed in the same chunks,
relabelled by the oracle; ``push``, trained on demonstrations under the lean whose labels compensate each
lean once begun; ``push4``, the same for 4 epochs, selected under the lean; ``push4_dagger``, those after
one DAgger round under the lean; ``stiff``, trained on demonstrations on the arm of each ``arm_stiffness``
point, selected on that arm."""


def trained_runs(artifacts_dir: Path, training: str, axis: str, value: int, seed: int) -> dict[str, Path]:
    """V's and V+T's runs for ``training`` (:data:`TRAININGS`) at ``value`` of ``axis``, training seed
    ``seed``, trained at ``quick`` where missing (the shipped models need none)."""
    from safediff_core.shipping import shipped_run

    execute = value if axis == "execute" else 1  # the regime the models are selected in
    if training == "shipped":
        return {m: shipped_run("quick", m) for m in ("safediff_v", "safediff")}
    if training == "push":
        return push_trained_runs(artifacts_dir, "quick", seed)
    if training.startswith("push4"):
        runs = push_trained_runs(artifacts_dir, "quick", seed, epochs=4, select_under_push=True)
        if training == "push4_dagger":  # their own loops under the lean, relabelled compensating it
            lean = push_dataset(artifacts_dir, "quick")
            runs = dagger_runs(artifacts_dir, "quick", runs, execute, seed, lean, "tool_lean")
        return runs
    if training == "stiff":
        return stiffness_trained_runs(artifacts_dir, "quick", seed, arm_setting(value))
    runs = selected_runs(artifacts_dir, "quick", execute, seed)
    if training == "dagger":
        return dagger_runs(artifacts_dir, "quick", runs, execute, seed)
    if training == "rule":
        return rule_relabelled_runs(artifacts_dir, "quick", runs, execute, seed)
    return runs


def main(
    artifacts: Path,
    results: Path,
    *,
    axis: str = "execute",
    values: Sequence[int] = (1, 2, 4, 8),
    training: str = "shipped",
    seeds: Sequence[int] = (0,),
    episodes: int = 40,
    references: Sequence[str] = ("oracle", "admittance", "proprio", "geometric"),
    scheduler: str | None = None,
) -> list[dict]:
    """``benchmarks/calibration_study.py``: every reference and V, V+T (force intact and ablated) of
    ``training`` per seed at each of ``values`` of ``axis``, evaluated into the results log ``results``
    (resumable); on the ``execute`` axis also V+T's force sensitivity in its regime
    (``<stem>_sensitivity.json``). Rewrites the markdown beside ``results`` and returns the log's rows."""
    if axis not in AXES or training not in TRAININGS:
        raise ConfigError(f"unknown axis {axis!r} or training {training!r}: axes {AXES}, trainings {TRAININGS}")
    if training == "stiff" and axis != "arm_stiffness":
        raise ConfigError("--training stiff trains on the arm of each point of --axis arm_stiffness")
    sensitivity = results.with_name(results.stem + "_sensitivity.json")

    def variants_at(value: int) -> list[Variant]:
        variants = reference_variants(tuple(references))
        for seed in seeds:
            runs = trained_runs(artifacts, training, axis, value, seed)
            variants += learned_variants(runs, seed)
            if axis == "execute":  # the probe plans calm: its regime is the executed states
                run_sensitivity(sensitivity, runs["safediff"], axis, value, training, seed)
        return variants

    rows = run_axis(
        axis, tuple(values), variants_at, results, eval_dir(artifacts, "quick"), episodes=episodes,
        training=training, scheduler=scheduler,
    )  # fmt: skip
    markdown = calibration_markdown(rows, sensitivity=read_rows(sensitivity))  # rows of many calls: no one wall time
    write_text_atomic(results.with_suffix(".md"), markdown)
    return rows

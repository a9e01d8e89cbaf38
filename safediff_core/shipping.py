"""Shipped models: where they live, how the notebooks choose between one and training their own,
and how ``make reproduce`` ships its runs and checks them.

``pretrained/<profile>/<name>/`` (below the project root, :mod:`safediff_core.paths`) holds the
``quick`` models that ``make reproduce`` trained, with int8 weights, so a notebook plans with a
trained SafeDiff at once instead of training it first (the notebooks' fast path,
``use_pretrained = True``). A shipped model mirrors a training run folder, so everything that reads a
run reads a shipped model too. ``name`` is the method for the main-simulator planners (``safediff``,
``haptic_act``, ...) and the Table 2 recipe for the real-proxy trainings (``safediff_real``, ...):

* ``best/``: the checkpoint (``models.checkpoint``), its weight matrices stored as int8 with one
  scale per row (``models.weight_encoding``);
* ``train_log.csv``: the run's training curves (the notebooks plot them);
* ``provenance.json``: commit, profile, seed, machine and the run folder it was exported from;
* ``teacher/``: for a distilled student (SafeDiff's planners, ``training.recipes.distils``), the DDIM
  model it learned from, as ``best/`` and ``train_log.csv``: fine-tuning a student (a DAgger round)
  fine-tunes its teacher and distils again, so the fast path needs it;
* ``check.json``: what the shipped weights do on a few ``test_unseen`` scenarios, measured at export
  (:func:`export_pretrained`) and re-measured by :func:`check_pretrained` (the tests do so for every
  shipped model).

int8 quarters the files. Loading decodes the weights into the float32 model, so a shipped model plans
like the run it came from but not bit-identically: its own closed-loop numbers are those of
``check.json``, and the committed figures come from the float32 runs of ``make reproduce``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from safediff_core.data.generate import PREVIEW_EPISODES, default_dataset_dir, ensure_dataset
from safediff_core.errors import SafeDiffError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate
from safediff_core.models.checkpoint import load_checkpoint, save_checkpoint
from safediff_core.paths import ProjectPaths, relative_to_root
from safediff_core.task.methods import learned_methods
from safediff_core.training.real_proxy import trained_recipe_runs
from safediff_core.training.runs import run_dir_for, run_is_complete, teacher_checkpoint, train_for_profile
from safediff_core.utils.atomic import temporary_name, write_json_atomic
from safediff_core.utils.provenance import Stopwatch, write_provenance

SHIPPED_PROFILES = ("quick",)
"""Profiles whose models are shipped: ``smoke`` models mean nothing, ``full`` ones are too slow to make."""
SHIPPED_ENCODING = "int8"
"""How the shipped checkpoints store their weights (``models.weight_encoding``)."""


class PretrainedError(SafeDiffError):
    """A shipped model that is missing, incomplete or does not do what it recorded."""


@dataclass(frozen=True)
class ShippedModel:
    """Where one shipped model lives."""

    profile: str
    name: str
    """The method, or the Table 2 recipe of a real-proxy training."""
    root: Path | None = None
    """The ``pretrained/`` folder; ``None``: the project root's (:class:`~safediff_core.paths.ProjectPaths`)."""

    @property
    def folder(self) -> Path:
        root = self.root if self.root is not None else ProjectPaths.find().pretrained
        return Path(root) / self.profile / self.name

    @property
    def checkpoint(self) -> Path:
        return self.folder / "best"

    def provenance(self) -> dict:
        path = self.folder / "provenance.json"
        if not path.exists():
            raise PretrainedError(f"{path} is missing: {self.folder} is not a complete shipped model")
        return json.loads(path.read_text())

    def available(self, seed: int) -> bool:
        """Shipped, complete, and trained with training seed ``seed``."""
        complete = all((self.folder / name).exists() for name in ("best/config.json", "provenance.json", "check.json"))
        return complete and self.provenance().get("seed") == seed


def source_run_name(run_dir: Path) -> str:
    """The name of the training run a folder holds: its own for a run folder, the run it was exported
    from for a shipped model (so a check written against run names holds on both paths)."""
    path = Path(run_dir) / "provenance.json"
    source = json.loads(path.read_text()).get("source_run") if path.exists() else None
    return source or Path(run_dir).name


def shipped_run(profile: str, name: str, seed: int = 0, root: Path | None = None) -> Path | None:
    """The shipped model's folder (a run folder) for ``profile``, ``name`` (a method or a Table 2
    recipe) and training ``seed``, or None where none is shipped."""
    model = ShippedModel(profile, name, root)
    return model.folder if model.available(seed) else None


def pick_shipped(profile: str, name: str, seed: int, use_pretrained: bool) -> Path | None:
    """The shipped model ``name`` (a method or a Table 2 recipe) where ``use_pretrained`` and one is
    shipped for ``profile`` and training ``seed``, else None (the caller trains it). Prints which,
    so a reader knows whether the numbers below come from shipped weights."""
    shipped = shipped_run(profile, name, seed) if use_pretrained else None
    if shipped is not None:
        print(f"{name}: shipped model {shipped.parent.name}/{shipped.name} (use_pretrained=False trains it here)")
    elif use_pretrained:
        print(f"{name}: no shipped model at profile {profile!r}, seed {seed}: training it")
    return shipped


def notebook_runs(
    methods: list[str] | tuple[str, ...],
    artifacts_dir: Path,
    profile: str,
    seed: int = 0,
    use_pretrained: bool = True,
    progress: bool = True,
) -> dict[str, Path]:
    """Each method's run folder for a notebook: the shipped model (:func:`pick_shipped`) or a run
    trained here with the profile's recipe (the training dataset is generated first if needed)."""
    runs, data = {}, None
    for method in methods:
        runs[method] = pick_shipped(profile, method, seed, use_pretrained)
        if runs[method] is None:
            data = data or ensure_dataset(artifacts_dir, profile, seed, progress=progress)
            runs[method] = train_for_profile(data, artifacts_dir, profile, method, seed=seed, progress=progress)
    return runs


def notebook_dataset(artifacts_dir: Path, profile: str, seed: int = 0, use_pretrained: bool = True) -> Path:
    """The training dataset a notebook shows demonstrations of: whole when its models are trained
    here, its first :data:`PREVIEW_EPISODES` when they are shipped (seconds instead of minutes; the
    same episodes, which a later training completes into the whole set)."""
    shipped = use_pretrained and shipped_run(profile, "safediff", seed) is not None
    return ensure_dataset(artifacts_dir, profile, seed, episodes=PREVIEW_EPISODES if shipped else None, progress=False)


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
    model's check (and ``studies.weight_encoding``'s paired comparison) compares."""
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


def check_pretrained(profile: str, name: str, root: Path | None = None) -> list[str]:
    """Load the shipped model ``name``, re-measure its check scenarios, and list what differs from
    ``check.json``."""
    model = ShippedModel(profile, name, root)
    path = model.folder / "check.json"
    if not path.exists():
        raise PretrainedError(f"{path} is missing: no shipped model {name!r} at profile {profile}")
    _, _, meta = load_checkpoint(model.checkpoint)  # a clear error for a broken checkpoint first
    return check_deviations(json.loads(path.read_text()), measure_check(meta["method"], model.checkpoint))


def remeasure_check(profile: str, name: str, root: Path | None = None) -> dict:
    """Measure the shipped model ``name`` on its check scenarios again and write that as its
    ``check.json``, with the commit of the code that measured it (``measured_at``). For a change of the
    simulator that every closed loop sees (the images of ``sim.robot_model.FRAMES_VERSION``): the
    weights stay the trained ones, and their check records what they do now."""
    from safediff_core.utils.provenance import git_commit

    model = ShippedModel(profile, name, root)
    _, _, meta = load_checkpoint(model.checkpoint)
    commit = git_commit()
    record = measure_check(meta["method"], model.checkpoint) | {"measured_at": commit}
    write_json_atomic(model.folder / "check.json", record)
    return record


def export_pretrained(run_dir: Path, name: str, profile: str, seed: int, root: Path | None = None) -> Path:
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
        kept = {k: v for k, v in meta.items() if k not in WRITTEN_FIELDS}  # save_checkpoint writes those
        teacher = teacher_checkpoint(run_dir / "best")
        if teacher is not None:  # fine-tuning a student (DAgger, sim to real) fine-tunes its teacher too
            _ship_checkpoint(teacher, staging / "teacher")
            kept["teacher"] = relative_to_root(target / "teacher" / "best")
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


WRITTEN_FIELDS = ("format", "method", "weights_sha256", "weight_encoding", "model_config", "diffusion_config")
"""The fields of a checkpoint's ``config.json`` that ``save_checkpoint`` writes itself."""


def _ship_checkpoint(checkpoint: Path, out: Path) -> None:
    """A distilled student's teacher, shipped beside it as ``teacher/`` (int8 ``best/`` and its log)."""
    model, normalizer, meta = load_checkpoint(checkpoint)
    kept = {k: v for k, v in meta.items() if k not in WRITTEN_FIELDS}
    save_checkpoint(out / "best", model, meta["method"], normalizer, extra=kept, encoding=SHIPPED_ENCODING)
    shutil.copyfile(Path(checkpoint).parent / "train_log.csv", out / "train_log.csv")


def _swap_in(staging: Path, target: Path) -> None:
    """Replace the folder ``target`` by ``staging`` (two renames; the old one is removed after)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    old = target.with_name(f".{target.name}.old")
    shutil.rmtree(old, ignore_errors=True)
    if target.exists():
        target.rename(old)
    staging.rename(target)
    shutil.rmtree(old, ignore_errors=True)


def shipped_sources(artifacts_dir: Path, profile: str, seed: int = 0) -> tuple[dict[str, Path], dict[str, Path]]:
    """The run folders ``make reproduce`` ships (complete or not), as (main-simulator runs by method,
    real-proxy runs by Table 2 recipe): every learned method's run of the notebooks and notebook 06's
    trainings (``training.real_proxy.trained_recipe_runs``)."""
    data = default_dataset_dir(artifacts_dir, profile, seed)
    main = {m: run_dir_for(artifacts_dir, profile, m, data, seed) for m in learned_methods()}
    return main, trained_recipe_runs(artifacts_dir, profile, seed)


def refresh_pretrained(
    main_runs: Mapping[str, Path],
    proxy_runs: Mapping[str, Path],
    profile: str,
    seed: int = 0,
    root: Path | None = None,
) -> dict[str, Path]:
    """Ship the completed runs ``make reproduce`` trained (it calls this after its notebooks): the
    main-simulator runs, named by their method, and the real-proxy trainings, named by their Table 2
    recipe (:func:`shipped_sources` lists both). Only at the shipped profiles and training
    seed 0, the notebooks' default."""
    if profile not in SHIPPED_PROFILES or seed != 0:
        return {}
    sources = {**main_runs, **proxy_runs}
    return {
        name: export_pretrained(run, name, profile, seed, root)
        for name, run in sources.items()
        if run_is_complete(run, profile, proxy=name in proxy_runs, seed=seed)
        and not _already_shipped(profile, name, run, seed, root)
    }


def _already_shipped(profile: str, name: str, run: Path, seed: int, root: Path | None) -> bool:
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

"""Command line: ``python -m safediff_core {generate,train,evaluate,import,bench,notebooks} ...``.

The commands and their outputs are a contract (``docs/usage.md``, "Command line"): extend, do not break.

Bad input (unknown method, split, profile or door; episodes <= 0; a file that is not what it should
be) raises a :class:`~safediff_core.errors.SafeDiffError`: one clear error line on stderr and exit
status 2. Any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

from safediff_core.errors import ConfigError, SafeDiffError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.paths import ROOT_VARIABLE, ProjectPaths
from safediff_core.task.methods import METHODS, get_method, learned_methods
from safediff_core.task.profiles import PROFILES, get_profile
from safediff_core.task.regime import Regime
from safediff_core.task.splits import SPLITS, splits_with_role
from safediff_core.utils.atomic import ensure_output_file, ensure_output_folder


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m safediff_core", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rooted = argparse.ArgumentParser(add_help=False)
    rooted.add_argument(
        "--root",
        type=Path,
        default=None,
        help=f"the project checkout (artifacts/, pretrained/, notebooks/); default ${ROOT_VARIABLE}, "
        "else the checkout the working directory lies in",
    )
    ev = sub.add_parser(
        "evaluate", parents=[rooted], help="run a method on a scenario set; writes metrics.json and traces.parquet"
    )
    ev.add_argument("--method", required=True, help=f"one of {', '.join(METHODS)}")
    ev.add_argument("--split", required=True, help=f"one of {', '.join(SPLITS)}")
    ev.add_argument("--episodes", type=int, default=None, help="scenarios to run (default: the profile's)")
    ev.add_argument("--profile", default="quick", help=f"one of {', '.join(PROFILES)} (sets defaults)")
    ev.add_argument("--seed", type=int, default=0, help="base seed of the scenario set")
    ev.add_argument("--hinge-noise", type=float, default=0.03, help="geometric planner's hinge error (m)")
    ev.add_argument("--lateral-offset", type=float, default=0.0, help="geometric planner's target offset (m)")
    Regime.add_arguments(ev, what="the conditions the scenarios run under")
    ev.add_argument(
        "--force-ablation",
        default=None,
        help="learned methods: show the training mean force (mean), another training episode's (other) or zeros",
    )
    ev.add_argument("--checkpoint", default=None, help="run directory of a trained model")
    ev.add_argument(
        "--pretrained",
        action="store_true",
        help="plan with the shipped model of --method at --profile (pretrained/ under --root)",
    )
    ev.add_argument("--workers", type=int, default=None, help="worker processes (default: the profile's)")
    ev.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a Dask scheduler (the cluster extra)")
    ev.add_argument("--batch", type=int, default=1, help="environments per worker planned in one batch (learned)")
    ev.add_argument("--out", required=True, type=Path, help="output directory")
    gen = sub.add_parser("generate", help="generate a scenario set of demonstrations (resumable)")
    gen.add_argument("--profile", default="quick", help=f"one of {', '.join(PROFILES)}")
    gen.add_argument("--split", required=True, help=f"one of {', '.join(SPLITS)}")
    gen.add_argument("--out", required=True, type=Path, help="dataset directory (one folder per split inside)")
    gen.add_argument("--episodes", type=int, default=None, help="scenarios (default: the profile's split size)")
    gen.add_argument("--seed", type=int, default=0, help="base seed of the scenario set")
    gen.add_argument("--workers", type=int, default=None, help="local worker processes (default: the profile's)")
    gen.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of a Dask scheduler (the cluster extra)")
    gen.add_argument("--episodes-per-shard", type=int, default=16)
    gen.add_argument("--executor", type=Path, default=None, help="onpolicy split: run directory of the executed model")
    gen.add_argument("--executor-rule", default=None, help="onpolicy split: a non-learned executor (proprio)")
    gen.add_argument(
        "--demonstrator",
        default="oracle",
        help="who labels: oracle (privileged; compensates a push it applies) or reactive (relief read off the force)",
    )
    Regime.add_arguments(gen, what="the demonstrations' conditions; --execute: an executor's planned states per plan")
    tr = sub.add_parser("train", help="train a learned planner on a generated dataset")
    tr.add_argument("--method", required=True, help=f"one of {', '.join(learned_methods())}")
    tr.add_argument(
        "--profile", default="quick", help=f"one of {', '.join(PROFILES)} (sets epochs, recipe and network)"
    )
    tr.add_argument("--data", required=True, type=Path, help="dataset directory (with the --split inside)")
    tr.add_argument("--split", default="train", help="split to train on: train, or proxy_train (real-proxy)")
    tr.add_argument("--fraction", type=float, default=1.0, help="train on the first FRACTION of its episodes")
    tr.add_argument(
        "--init-from", type=Path, default=None, help="fine-tune: start from this run's best/ (or a checkpoint folder)"
    )
    tr.add_argument(
        "--add",
        type=Path,
        action="append",
        default=[],
        help="a split folder (e.g. DATASET/onpolicy) whose episodes join the training windows; repeatable",
    )
    tr.add_argument(
        "--teacher",
        type=Path,
        default=None,
        help="distil: a trained DDIM run of --method whose plans a one-pass student learns (see --student-dims)",
    )
    tr.add_argument(
        "--student-dims",
        type=int,
        nargs="+",
        default=None,
        help="with --teacher: the student's U-Net channels (default: the profile's student network)",
    )
    tr.add_argument("--out", required=True, type=Path, help="run directory for checkpoints and the log")
    tr.add_argument("--epochs", type=int, default=None)
    tr.add_argument("--batch-size", type=int, default=None, help="default: the profile's recipe")
    tr.add_argument("--rollouts", type=int, default=None, help="closed-loop val episodes per epoch (0: none)")
    tr.add_argument("--seed", type=int, default=0)
    Regime.add_arguments(tr, prefix="rollout-", what="of the validation rollouts that choose best/")
    imp = sub.add_parser("import", help="import robot recordings (the schema of safediff_core.data.recordings)")
    imp.add_argument("--recordings", required=True, type=Path, help="folder with recording.json and episode_*.npz")
    imp.add_argument("--out", required=True, type=Path, help="dataset directory to import into")
    imp.add_argument("--split", default="proxy_train", help="split folder to create (default: proxy_train)")
    bench = sub.add_parser("bench", help="measure the performance figures (with their references) into a JSON")
    bench.add_argument("--out", required=True, type=Path)
    bench.add_argument("--quick", action="store_true", help="tiny version (seconds), for tests")
    nb = sub.add_parser(
        "notebooks",
        parents=[rooted],
        help="run every notebook with papermill, training every model, then ship the models (make reproduce)",
    )
    nb.add_argument("--profile", default="quick", help=f"one of {', '.join(PROFILES)}")
    nb.add_argument("--seed", type=int, default=0)
    nb.add_argument("--only", nargs="+", metavar="NN", help="run only these notebooks (two-digit numbers), in order")
    gr = sub.add_parser(
        "grade", help="grade students' notebooks: a table of points per file and exercise, and a JSON report"
    )
    gr.add_argument(
        "submissions", nargs="+", type=Path, help="a class folder (a folder per student), or notebooks and folders"
    )
    gr.add_argument(
        "--out", type=Path, default=None, help="folder: grades.csv, totals.csv, gradescope/<student>.json, report.json"
    )
    gr.add_argument("--timeout", type=float, default=None, help="seconds one exercise cell may run (default 120)")
    gr.add_argument("--jobs", type=int, default=1, help="exercises graded at a time, each in its own process")
    gr.add_argument(
        "--student-pattern", default=None, help="regex with a (?P<student>...) group matched on each file's path"
    )
    gr.add_argument(
        "--notebooks", nargs="+", metavar="NN", help="the notebooks every student hands in (default: all seen)"
    )
    bk = sub.add_parser(
        "book", parents=[rooted], help="build the course site: the executed notebooks and the figures as HTML"
    )
    bk.add_argument("--out", type=Path, default=Path("build/book"), help="the site's folder (default build/book)")
    bk.add_argument("--profile", default="quick", help="whose executed notebooks to take (default quick)")
    st = sub.add_parser(
        "student-notebooks", parents=[rooted], help="regenerate notebooks/ from the instructor's sources (instructor/)"
    )
    st.add_argument("--check", action="store_true", help="write nothing; exit 1 when notebooks/ is out of date")
    return parser


def _grade(args: argparse.Namespace) -> int:
    from safediff_core.exercises.roster import find_submissions, grade_class
    from safediff_core.exercises.submissions import TIMEOUT_S

    submissions, not_graded = find_submissions(args.submissions, args.student_pattern, args.notebooks)
    if args.out is not None:
        ensure_output_folder(args.out)
    timeout = args.timeout if args.timeout is not None else TIMEOUT_S
    grades = grade_class(submissions, not_graded, jobs=args.jobs, timeout_s=timeout)
    print(grades.table().to_string(float_format=lambda v: f"{v:g}"))
    for student in grades.students:
        for row in student.rows:
            if row.result.earned < row.result.points:
                print(f"{student.student} ({row.file}): {row.result}")
    for file, reason in grades.not_graded:
        print(f"not graded: {file}: {reason}")
    if args.out is not None:
        print(f"-> {grades.write(args.out)}")
    return 0


def _student_notebooks(args: argparse.Namespace) -> int:
    from safediff_core.exercises.student_version import stale_student_notebooks, write_student_notebooks

    paths = ProjectPaths.find(args.root)
    if args.check:
        stale = stale_student_notebooks(paths)
        if stale:
            print(f"out of date with instructor/: {', '.join(stale)} (run: python -m safediff_core student-notebooks)")
            return 1
        print("notebooks/ is what instructor/ generates")
        return 0
    for path in write_student_notebooks(paths):
        print(f"wrote {path.relative_to(paths.root)}")
    return 0


def _shipped_checkpoint(args: argparse.Namespace) -> str:
    """``--pretrained``: the shipped model of ``--method`` at ``--profile`` below the project root."""
    if args.checkpoint is not None:
        raise ConfigError("give --checkpoint or --pretrained, not both")
    if not get_method(args.method).learned:
        raise ConfigError(f"{args.method!r} is a non-learned planner: it has no shipped model")
    from safediff_core.shipping import SHIPPED_PROFILES, ShippedModel

    paths = ProjectPaths.find(args.root)
    model = ShippedModel(args.profile, args.method, paths.pretrained)
    if not model.available(seed=0):
        raise ConfigError(
            f"no shipped model {args.method!r} at profile {args.profile!r} under {paths.pretrained} "
            f"(shipped profiles: {', '.join(SHIPPED_PROFILES)}; set --root or {ROOT_VARIABLE} to the checkout)"
        )
    return str(model.checkpoint)


def _evaluate(args: argparse.Namespace) -> int:
    profile = get_profile(args.profile)
    if args.pretrained:
        args.checkpoint = _shipped_checkpoint(args)
    config = EvalConfig(
        method=args.method,
        split=args.split,
        episodes=args.episodes if args.episodes is not None else profile.eval_episodes,
        seed=args.seed,
        regime=Regime.from_arguments(args),
        hinge_noise_m=args.hinge_noise,
        lateral_offset_m=args.lateral_offset,
        workers=args.workers if args.workers is not None else profile.workers,
        scheduler=args.scheduler,
        checkpoint=args.checkpoint,
        batch=args.batch,
        force_ablation=args.force_ablation,
    )
    ensure_output_folder(args.out)
    from safediff_core.evaluation.evaluate import evaluate, write_results  # loads the simulator

    start = time.perf_counter()
    metrics, traces = evaluate(config)
    metrics["wall_time_s"] = round(time.perf_counter() - start, 2)
    write_results(args.out, metrics, traces)
    summary = ", ".join(
        f"{k} {metrics[k]:.2f}" for k in ("SuR", "AHF", "MHF", "SaR95@5", "SaR95@10") if metrics[k] == metrics[k]
    )
    failed = len(metrics.get("errors", {}))
    ran = f"{metrics['episodes']} episodes" + (f", {failed} of {config.episodes} failed" if failed else "")
    print(f"{config.method} on {config.split} ({ran}): {summary} -> {args.out}")
    if failed:
        print(
            f"error: {failed} of {config.episodes} episodes failed; their errors are in {args.out}/metrics.json",
            file=sys.stderr,
        )
        return 1
    return 0


def _train(args: argparse.Namespace) -> int:
    if not get_method(args.method).learned:
        raise ConfigError(
            f"{args.method!r} is a non-learned planner and needs no training: "
            f"trainable are {', '.join(learned_methods())}"
        )
    training_splits = splits_with_role("train")
    if args.split not in training_splits:
        raise ConfigError(f"--split {args.split!r} holds no demonstrations: choose one of {', '.join(training_splits)}")
    from safediff_core.training import (
        TrainingData,
        diffusion_config_for_profile,
        model_config_for_profile,
        student_configs,
        train_config_for_profile,
        train_planner,
    )

    for folder in args.add:
        if folder.name not in splits_with_role("extra") or not (folder / "episodes.parquet").exists():
            raise ConfigError(
                f"--add {folder}: expected a generated split folder named one of {', '.join(splits_with_role('extra'))}"
            )
    if args.student_dims is not None and args.teacher is None:
        raise ConfigError("--student-dims sets a distilled student's network: give its --teacher")
    data = TrainingData(args.data, args.split, args.fraction, args.init_from, tuple(args.add), args.teacher)
    config = train_config_for_profile(
        args.profile,
        proxy=data.proxy,
        dagger=data.dagger,
        epochs=args.epochs,
        batch_size=args.batch_size,
        seed=args.seed,
        rollout_episodes=args.rollouts,
        rollout_regime=Regime.from_arguments(args, prefix="rollout-"),
    )
    ensure_output_folder(args.out)
    if args.teacher is not None:
        model_config, diffusion = student_configs(args.profile, args.method, args.student_dims)
    else:
        model_config = model_config_for_profile(args.profile, args.method)
        diffusion = diffusion_config_for_profile(args.profile, args.method)
    report = train_planner(data, args.out, args.method, model_config, config, diffusion)
    best = report.best or {}
    chosen = ", ".join(f"{k} {best[k]:.4g}" for k in ("val_loss", "rollout_SuR", "rollout_AHF") if k in best)
    print(
        f"{args.method}: {report.epochs} epochs over {report.windows} windows in {report.seconds:.0f} s; "
        f"best epoch {best.get('epoch')} ({chosen}) -> {args.out}/best"
    )
    return 0


def _generate(args: argparse.Namespace) -> int:
    from safediff_core.data.generate import GenerateConfig, generate

    profile = get_profile(args.profile)
    config = GenerateConfig(
        split=args.split,
        out=args.out,
        profile=args.profile,
        episodes=args.episodes,
        seed=args.seed,
        workers=args.workers if args.workers is not None else profile.workers,
        scheduler=args.scheduler,
        episodes_per_shard=args.episodes_per_shard,
        executor=args.executor,
        executor_rule=args.executor_rule,
        demonstrator=args.demonstrator,
        regime=Regime.from_arguments(args),
    )
    ensure_output_folder(args.out)
    report = generate(config)
    print(
        f"{report.split}: {report.episodes} episodes in {report.shards} shards ({report.skipped_shards} already "
        f"complete); generated {report.generated_episodes} in {report.seconds:.1f} s "
        f"({report.generated_episodes / report.seconds:.2f} episodes/s) -> {config.split_dir}"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = _build_parser()
    args = parser.parse_args(argv)
    out = getattr(args, "out", None)
    try:
        created = out is not None and not Path(out).exists()
    except OSError:  # a name the file system cannot hold: the command's own check names it
        created = False
    try:
        return _run(args)
    except SafeDiffError as err:
        if created and Path(out).is_dir():  # a refused command leaves no empty --out behind
            with contextlib.suppress(OSError):
                Path(out).rmdir()
        print(f"error: {err}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    """Dispatch one parsed command."""
    if args.command == "evaluate":
        return _evaluate(args)
    if args.command == "train":
        return _train(args)
    if args.command == "generate":
        return _generate(args)
    if args.command == "import":
        from safediff_core.data.recordings import import_recordings

        report = import_recordings(args.recordings, ensure_output_folder(args.out), args.split)
        print(f"imported {report.episodes} episodes ({report.steps} ticks) -> {report.split_dir}")
        return 0
    if args.command == "bench":
        from safediff_core.perf.bench import run_bench

        ensure_output_file(args.out)
        record = run_bench(args.out, quick=args.quick)
        for key, value in record["figures"].items():
            print(f"{key:32s} {value:.3f}")
        return 0
    if args.command == "grade":
        return _grade(args)
    if args.command == "book":
        from safediff_core.book import book_sources, build_book

        get_profile(args.profile)
        index = build_book(book_sources(ProjectPaths.find(args.root), args.profile), args.out)
        print(f"the course site: {index}")
        return 0
    if args.command == "student-notebooks":
        return _student_notebooks(args)
    if args.command == "notebooks":
        from safediff_core.shipping import refresh_pretrained, shipped_sources
        from safediff_core.utils.notebook_runner import run_all

        get_profile(args.profile)
        paths = ProjectPaths.find(args.root)
        run_all(args.profile, args.seed, only=args.only, paths=paths)
        main_runs, proxy_runs = shipped_sources(paths.artifacts, args.profile, args.seed)
        shipped = refresh_pretrained(main_runs, proxy_runs, args.profile, args.seed, paths.pretrained)
        for method, folder in shipped.items():
            print(f"shipped {method}: {folder.relative_to(paths.root)}")
        return 0
    return 1

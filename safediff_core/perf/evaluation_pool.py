"""What one pool of workers for a table's evaluations saves: notebook 06's Table 2, run the way the
notebooks ran it before (:func:`~safediff_core.evaluation.evaluate.evaluate` per cell, each starting
its own two worker processes) and through :func:`~safediff_core.evaluation.evaluate.evaluate_many`.

Table 2 is the case it was built for: 24 evaluations of 10 trials each (every recipe's shipped
``quick`` model and the two references in the three cells), so that each evaluation's few seconds of
start-up (spawning the workers, importing torch, loading the model, building 5 environments) weigh
against about as many seconds of episodes. ``evaluate`` keeps nothing and ``evaluate_many`` writes
into a fresh folder each round, so nothing is read back from an earlier run; the record says whether
every cell's traces are the same both ways.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.evaluation.evaluate import evaluate, evaluate_many
from safediff_core.shipping import pick_shipped
from safediff_core.studies.table2 import table2_cell_jobs
from safediff_core.task.profiles import get_profile
from safediff_core.training.real_proxy import RECIPES


def shipped_table2_runs(profile: str = "quick", seed: int = 0) -> dict[str, Path]:
    """Every Table 2 recipe's shipped run folder: a zero-shot row's simulation model, a trained row's own."""
    runs = {}
    for recipe in RECIPES:
        name = recipe.key if recipe.fraction else recipe.method
        runs[recipe.key] = pick_shipped(profile, name, seed, use_pretrained=True)
        if runs[recipe.key] is None:
            raise ConfigError(f"no shipped {profile} model {name!r} in pretrained/: run make reproduce first")
    return runs


def evaluation_pool_cost(profile: str = "quick", seed: int = 0, rounds: int = 2) -> dict:
    """Wall time of Table 2's evaluations one after another and on one pool, alternated ``rounds``
    times (the machine's speed drifts over minutes; alternating puts both ways under the same
    drift), and whether every cell's traces agree."""
    runs = shipped_table2_runs(profile, seed)
    one_by_one, on_one_pool, same = [], [], True
    for _ in range(rounds):
        with tempfile.TemporaryDirectory(prefix="safediff-pool-") as tmp:
            jobs = table2_cell_jobs(runs, get_profile(profile), seed, Path(tmp))
            start = time.perf_counter()
            alone = {key: evaluate(config, progress=False) for key, (config, _) in jobs.items()}
            one_by_one.append(time.perf_counter() - start)
            start = time.perf_counter()
            pooled = evaluate_many(jobs, progress=False)
            on_one_pool.append(time.perf_counter() - start)
        same = same and all(pooled[key][1].equals(alone[key][1]) for key in jobs)
    return {
        "evaluations": len(jobs),
        "scenarios": sum(config.episodes for config, _ in jobs.values()),
        "workers": next(iter(jobs.values()))[0].workers,
        "one_by_one_s": one_by_one,
        "one_pool_s": on_one_pool,
        "speed_up": sum(one_by_one) / sum(on_one_pool),
        "traces_identical": same,
    }


def _seconds(values: list[float]) -> str:
    return ", ".join(f"{v:.1f}" for v in values)


def evaluation_pool_markdown(record: dict) -> str:
    f, machine = record["figures"], record["machine"]
    return (
        f"Table 2's evaluations (notebook 06) at commit `{record['git_commit'][:12]}` on "
        f"{machine['cpu_count']} cores ({machine.get('cpu', machine['processor'])}): {f['evaluations']} "
        f"evaluations, {f['scenarios']} scenarios in all, {f['workers']} worker processes, the shipped `quick` "
        "models.\n\n"
        "The two ways alternate, round by round.\n\n"
        "| way | wall per round (s) |\n|---|---|\n"
        f"| one after another (`evaluate` per cell, its own workers each) | {_seconds(f['one_by_one_s'])} |\n"
        f"| one pool (`evaluate_many`) | {_seconds(f['one_pool_s'])} |\n\n"
        f"Speed-up {f['speed_up']:.2f}x (total against total); every cell's traces identical both ways: "
        f"{'yes' if f['traces_identical'] else 'no'}.\n"
    )

"""Where a ``make reproduce`` spent its time, read from what it left: the executed notebooks' cell
durations (papermill's ``metadata.papermill.duration``) and every training's ``train_log.csv``.

Given several checkouts that each ran ``make reproduce`` (a clean clone per commit), it sets them
side by side: the minutes of each notebook's cells, the trainings' sum, and the cells that ran the
tables' evaluations (found by the call they make), so that a change to one part is seen apart from
a machine that drifted in the others.
"""

from __future__ import annotations

import csv
import json
import subprocess
from collections.abc import Sequence
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.utils.measurement import write_measurement

EVALUATION_CALLS = ("evaluate_many(", "evaluate_once(", "evaluate_table2_cells(", "evaluate_shift_ablation(")
"""What a cell that evaluates a table calls (a cell that also trains is counted as training)."""
TRAINING_CALLS = ("notebook_runs(", "recipe_runs(", "dagger(")


def _cells(notebook: Path) -> list[tuple[float, str]]:
    cells = json.loads(notebook.read_text())["cells"]
    return [
        (float(c.get("metadata", {}).get("papermill", {}).get("duration") or 0.0), "".join(c["source"]))
        for c in cells
        if c["cell_type"] == "code"
    ]


def reproduce_times(root: Path, profile: str = "quick", wall_s: float | None = None) -> dict:
    """One checkout's ``make reproduce``: commit, minutes per notebook, trainings and evaluation cells;
    ``wall_s``, the command's whole wall time as its caller timed it, where given."""
    root = Path(root)
    executed = sorted((root / "artifacts" / profile / "executed").glob("*.ipynb"))
    if not executed:
        raise ConfigError(f"{root} holds no executed notebooks under artifacts/{profile}/executed: run make reproduce")
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
    notebooks, evaluation_s = {}, 0.0
    for notebook in executed:
        cells = _cells(notebook)
        notebooks[notebook.stem] = sum(d for d, _ in cells) / 60
        evaluation_s += sum(
            d
            for d, source in cells
            if any(call in source for call in EVALUATION_CALLS) and not any(call in source for call in TRAINING_CALLS)
        )
    trainings = []
    for log in sorted((root / "artifacts" / profile / "runs").glob("*/train_log.csv")):
        rows = list(csv.DictReader(log.open()))
        if rows:
            trainings.append(float(rows[-1]["seconds"]))
    return {
        "root": str(root),
        "git_commit": commit or "unknown",
        "notebook_minutes": notebooks,
        "cells_minutes": sum(notebooks.values()),
        "trainings": len(trainings),
        "training_minutes": sum(trainings) / 60,
        "evaluation_cells_s": evaluation_s,
        "make_reproduce_wall_s": wall_s,
    }


def _row(label: str, values: list[float], digits: int) -> str:
    return f"| {label} | " + " | ".join(f"{v:.{digits}f}" for v in values) + " |"


def reproduce_times_markdown(record: dict) -> str:
    runs = record["figures"]["runs"]
    head = "| | " + " | ".join(f"`{r['git_commit'][:7]}`" for r in runs) + " |\n|---|" + "---|" * len(runs) + "\n"
    rows = [
        _row(f"{name} (min)", [r["notebook_minutes"].get(name, 0.0) for r in runs], 2)
        for name in runs[0]["notebook_minutes"]
    ]
    if all(r.get("make_reproduce_wall_s") for r in runs):
        walls = [r["make_reproduce_wall_s"] / 60 for r in runs]
        rows.insert(0, _row("`make reproduce`, as its caller timed it (min)", walls, 1))
    rows += [
        _row("every cell (min)", [r["cells_minutes"] for r in runs], 2),
        _row("trainings, their logs' sum (min)", [r["training_minutes"] for r in runs], 2),
        _row("cells evaluating a table, no training (s)", [r["evaluation_cells_s"] for r in runs], 1),
    ]
    machine = record["machine"]
    return (
        f"`make reproduce` at `quick` from clean clones, read from their executed notebooks and training logs "
        f"(`benchmarks/reproduce_times.py`), on {machine['cpu_count']} cores "
        f"({machine.get('cpu', machine['processor'])}), one after another in the order given.\n\n"
        + head
        + "\n".join(rows)
        + "\n"
    )


def main(roots: Sequence[Path], out: Path, *, walls: Sequence[float] | None = None) -> str:
    """``benchmarks/reproduce_times.py``: :func:`reproduce_times` of each checkout in ``roots`` (``walls``:
    each run's wall time in s, in order) as the record ``out``; returns its markdown."""
    walls = list(walls) if walls else [None] * len(roots)
    if len(walls) != len(roots):
        raise ConfigError(f"--walls gives {len(walls)} times for {len(roots)} checkouts")
    runs = [reproduce_times(Path(root), wall_s=wall) for root, wall in zip(roots, walls, strict=True)]
    write_measurement(out, lambda: {"runs": runs}, reproduce_times_markdown)
    return Path(out).with_suffix(".md").read_text()

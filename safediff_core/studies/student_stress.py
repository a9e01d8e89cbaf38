"""The one-pass students against their DDIM teachers on doors outside the catalogue (the ``stress`` split).

The students shipped on their non-inferiority to the teachers on the catalogue's unseen doors. Doors
outside the catalogue's ranges (``sim.doors.STRESS_DOORS``: other widths, handle heights and insets,
colours of neither family) ask whether distillation bought its speed with generalisation: a student
learns to map each starting noise to its teacher's plan on the training doors' states, and nothing made
it do so on other doors. So each student is paired with its own teacher (two DDIM steps, the plans it
was distilled from) on the same calm ``stress`` scenarios, and judged on the paired interval
(:func:`interval_non_inferior`): non-inferior when the 95 % interval of its SuR difference lies above
-3 points and that of its AHF difference below +0.3 N, the margins the students shipped on
(``studies.samplers.NON_INFERIORITY``) at the interval's far end rather than the point estimate. The
oracle on the same scenarios says the doors can be opened at all.

The split is for evaluation only; nothing is trained, distilled or selected on it. The trainings are the
``quick`` recipe's from training seed 0, trained here where missing: the runs ``make reproduce`` ships,
found by fingerprint. The base seed of the scenarios is declared in the record before its first cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import evaluate
from safediff_core.shipping import notebook_runs
from safediff_core.studies.samplers import NON_INFERIORITY, SamplerEntry, sampler_table
from safediff_core.studies.table1 import interval_cell, interval_scores
from safediff_core.training.runs import teacher_checkpoint
from safediff_core.utils.atomic import write_json_atomic, write_text_atomic
from safediff_core.utils.provenance import declare, git_commit, machine_description

STRESS_BASE_SEED = 53
"""The stress scenarios' base seed: declared before the first cell, used by no other record."""
TEACHER, STUDENT = "DDIM-2 teacher", "one-pass student"


def interval_non_inferior(row: dict) -> bool:
    """Non-inferior on the paired interval: its SuR difference's 95 % interval above the SuR margin and
    its AHF difference's below the AHF margin (a student no worse, at the interval's worst end)."""
    return row["dSuR_ci"][0] >= NON_INFERIORITY["SuR"] and row["dAHF_ci"][1] <= NON_INFERIORITY["AHF"]


def declare_stress(path: Path, episodes: int, base_seed: int, methods: Sequence[str]) -> dict:
    """The comparison's declaration, written before its first cell (:func:`utils.provenance.declare`)."""
    declaration = {"split": "stress", "episodes": episodes, "base_seed": base_seed, "methods": list(methods)}
    return declare(path, declaration, "declares another comparison: a declared comparison is not re-chosen")


def student_stress(
    artifacts: Path, results_dir: Path, methods: Sequence[str] = ("safediff", "safediff_v"), episodes: int = 150,
    base_seed: int = STRESS_BASE_SEED, workers: int = 2,
) -> dict:  # fmt: skip
    """Train what is missing, pair every student with its teacher on ``episodes`` stress scenarios, score
    the oracle on them, and write ``student_stress.json`` and ``.md`` into ``results_dir``."""
    declaration = declare_stress(results_dir / "student_stress_declaration.json", episodes, base_seed, methods)
    runs = notebook_runs(list(methods), artifacts, "quick", 0, use_pretrained=False)
    rows = []
    for method in methods:
        student = runs[method] / "best"
        teacher = teacher_checkpoint(runs[method])
        if teacher is None:
            raise ValueError(f"{runs[method]} is no distilled student: nothing to pair it with")
        entries = [SamplerEntry(TEACHER, teacher, 2), SamplerEntry(STUDENT, student)]
        table = sampler_table(
            entries, method, TEACHER, split="stress", episodes=episodes, seed=base_seed, workers=workers
        )
        for row in table.to_dict("records"):
            rows.append({"method": method, **row, "interval_non_inferior": interval_non_inferior(row)})
    _, oracle_traces = evaluate(
        EvalConfig("oracle", "stress", episodes, seed=base_seed, workers=workers), progress=False
    )
    record = {
        "declaration": declaration,
        "rows": rows,
        "oracle": interval_scores(oracle_traces, ("SuR", "AHF", "MHF")),
        "margins": NON_INFERIORITY,
        "git_commit": git_commit(),
        "machine": machine_description(),
    }
    write_json_atomic(results_dir / "student_stress.json", record)
    write_text_atomic(results_dir / "student_stress.md", student_stress_markdown(record))
    return record


def student_stress_markdown(record: dict) -> str:
    """The record as a table: per method, teacher and student with SuR and AHF [95 %], the student's paired
    differences and both verdicts (on the point estimates, as the students shipped, and on the interval)."""
    d, oracle, margins = record["declaration"], record["oracle"], record["margins"]
    lines = [
        f"# One-pass students against their DDIM teachers on the stress doors ({d['episodes']} calm scenarios, "
        f"base seed {d['base_seed']})",
        "",
        f"Commit `{record['git_commit'][:12]}`, {record['machine'].get('cpu', record['machine']['processor'])}; "
        "`python benchmarks/student_stress.py` (`safediff_core.studies.student_stress`). Declared at "
        f"{d['commit'][:12]}, {d['declared_utc']}. The oracle (privileged: the true arc) opens "
        f"{interval_cell(oracle, 'SuR', 1)} % of them at {oracle['AHF']:.2f} N. "
        f"Margins: SuR {margins['SuR']:+g} points, AHF {margins['AHF']:+g} N.",
        "",
        "| method | planner | passes | SuR | AHF (N) | dSuR [95 %] | dAHF [95 %] (N) | non-inferior (point) | "
        "non-inferior (interval) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in record["rows"]:
        verdicts = [interval_cell(row, "dSuR", 1), interval_cell(row, "dAHF", 2)]
        verdicts += ["yes" if row[key] else "no" for key in ("non_inferior", "interval_non_inferior")]
        cells = [row["method"], row["label"], str(row["passes"]), interval_cell(row, "SuR", 1)]
        cells += [interval_cell(row, "AHF", 2), *(verdicts if row["label"] == STUDENT else ["-"] * 4)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(artifacts: Path, results_dir: Path, episodes: int = 150) -> str:
    """``benchmarks/student_stress.py``: the study, its markdown returned."""
    student_stress(artifacts, results_dir, episodes=episodes)
    return (results_dir / "student_stress.md").read_text()

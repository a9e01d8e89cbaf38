"""Which part of the force-aware reference carries it: the admittance planner with one of its parts
switched off, and under a lean the oracle that knows each push once it has begun.

The admittance planner (``policies.admittance``) refits the arc to the travelled tool positions and
relieves the measured harmful force. Switching one off at a time, on the calibration study's
``test_unseen`` scenarios (``studies.calibration``), shows which of the two does the work where the
force-blind planners fail; rows accumulate in one record, a later call replacing the rows it measures
again.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from safediff_core.studies.calibration import cell_scores
from safediff_core.task.regime import CALM
from safediff_core.utils.atomic import write_json_atomic, write_text_atomic
from safediff_core.utils.provenance import git_commit, machine_description

REFERENCE_PARTS = {
    "admittance (arc fit + force)": {},
    "arc fit only (gain 0)": {"gain": 0.0},
    "force only (fit held at the prior)": {"prior_weight": 1.0},
    "oracle compensating felt pushes (privileged)": None,
}
"""The admittance planner with one of its two parts switched off (``policies.admittance``), to show
which (the arc refitted to the travelled tool positions, or the relief of the measured harmful force)
carries it where others fail; and, under a push, the oracle that also knows each push once it has begun
and moves its plan against it (``policies.privileged.push_compensated``): what a planner that feels the
push at 10 Hz and answers it perfectly could reach. ``None`` marks that privileged planner."""


def reference_parts(
    values: tuple[int, ...], episodes: int = 40, seed: int = 0, lean_n: float | None = None
) -> list[dict]:
    """Each of :data:`REFERENCE_PARTS` on the study's ``test_unseen`` scenarios at each number of
    planned states executed per plan, calm or under the lean on the tool at ``lean_n`` N; one row
    each, with 95 % scenario-bootstrap intervals (``SuR``: under the lean each push's first tick exempt;
    ``SuR_a``: every state counted)."""
    import dataclasses

    from safediff_core.policies import AdmittanceConfig, AdmittancePlanner, run_episode
    from safediff_core.policies.privileged import PushCompensatingOracle
    from safediff_core.sim.env import DoorOpeningEnv
    from safediff_core.task.scenarios import scenario_set

    regime = CALM if lean_n is None else CALM.replace(disturbance="tool_lean", disturbance_size=lean_n)
    env = DoorOpeningEnv(regime.env_config("test_unseen", render=False))
    rows = []
    try:
        for value in values:
            for name, change in REFERENCE_PARTS.items():
                if change is None:
                    if lean_n is None:
                        continue  # without a push it is the oracle
                    planner = PushCompensatingOracle(env)
                else:
                    planner = AdmittancePlanner(admittance=dataclasses.replace(AdmittanceConfig(), **change))
                traces = [
                    run_episode(env, planner, seed=s.seed, door_id=s.door_id, episode=s.index, execute=value).trace
                    for s in scenario_set("test_unseen", episodes, seed)
                ]
                scores = cell_scores(pd.concat(traces, ignore_index=True), disturbed=lean_n is not None)
                rows.append({"execute": value, "lean_n": lean_n, "variant": name, "episodes": episodes, **scores})
    finally:
        env.close()
    return rows


def _row_key(row: dict) -> tuple:
    return row["execute"], row.get("lean_n"), row["variant"]


def reference_parts_markdown(rows: list[dict], episodes: int) -> str:
    """The record's rows as one table: SuR (b) and (a), AHF and MHF per (planned states, lean, variant)."""
    lines = [
        f"# The force-aware reference's parts ({episodes} `test_unseen` scenarios, base seed 0; commits "
        f"{', '.join(sorted({r['commit'][:12] for r in rows}))})",
        "",
        "SuR % [95% CI] (under the lean, reading (b): each push's first tick exempt; SuR (a): every state) / AHF N",
        "[95% CI] / MHF N. The lean: `tool_lean` of `sim.disturbance` at that force, 0.3 s of every 0.67 s.",
        "",
        "| planned states per plan | lean (N) | variant | SuR | SuR (a) | AHF | MHF |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lean = "calm" if r.get("lean_n") is None else f"{r['lean_n']:g}"
        sur_a = f"{r['SuR_a']:.0f}" if "SuR_a" in r else "-"
        lines.append(
            f"| {r['execute']} | {lean} | {r['variant']} | {r['SuR']:.0f} [{r['SuR_ci'][0]:.0f}, {r['SuR_ci'][1]:.0f}] "
            f"| {sur_a} | {r['AHF']:.2f} [{r['AHF_ci'][0]:.2f}, {r['AHF_ci'][1]:.2f}] | {r['MHF']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main(out: Path, *, values: Sequence[int] = (1, 8), episodes: int = 40, lean: float | None = None) -> str:
    """``benchmarks/reference_parts.py``: :func:`reference_parts` at ``values``, its rows (each with the
    commit) merged into the record ``out.json`` over any earlier rows of the same cells, the table
    written to ``out.md`` and returned."""
    record_path, markdown_path = out.with_suffix(".json"), out.with_suffix(".md")
    previous = json.loads(record_path.read_text())["rows"] if record_path.exists() else []
    start = time.perf_counter()
    rows = [{**r, "commit": git_commit()} for r in reference_parts(tuple(values), episodes, lean_n=lean)]
    measured = {_row_key(r) for r in rows}
    rows = [r for r in previous if _row_key(r) not in measured] + rows
    wall = time.perf_counter() - start
    write_json_atomic(
        record_path, {"machine": machine_description(), "wall_time_s_last_call": round(wall, 1), "rows": rows}
    )
    text = reference_parts_markdown(rows, episodes)
    write_text_atomic(markdown_path, text)
    return text

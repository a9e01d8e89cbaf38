"""One commit's Table 1 on two kinds of CPU: what the machine changes where the code and seed do not.

Both runs are ``make reproduce``'s (notebook 04's ``04_table1_long.csv`` and its provenance): the
committed ``figures/`` and another machine's ``figures/`` folder. A provenance written before it named
the CPU (``machine.cpu``) says only ``x86_64``; ``--ours-cpu`` / ``--other-cpu`` then name it, and the
record keeps both the provenance and the name given.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from safediff_core.errors import ConfigError
from safediff_core.studies.table1 import across_machines

TABLE = "04_table1_long"


def _run(folder: Path, cpu: str | None) -> tuple[pd.DataFrame, dict]:
    csv, provenance = Path(folder) / f"{TABLE}.csv", Path(folder) / f"{TABLE}.json"
    if not csv.exists() or not provenance.exists():
        raise ConfigError(f"{folder} holds no {TABLE}.csv with its provenance (a make reproduce figures/ folder)")
    record = json.loads(provenance.read_text())
    machine = record.get("machine", {})
    return pd.read_csv(csv), {
        "folder": str(folder),
        "git_commit": record.get("git_commit"),
        "profile": record.get("profile"),
        "seed": record.get("seed"),
        "created_utc": record.get("created_utc"),
        "machine": machine,
        "cpu": machine.get("cpu") or cpu,
    }


def machine_comparison(ours: Path, other: Path, ours_cpu: str | None = None, other_cpu: str | None = None) -> dict:
    """Table 1 of ``ours`` and ``other`` side by side (:func:`~safediff_core.studies.table1.across_machines`);
    refused when their profiles or seeds differ (then the machine is not the only difference)."""
    (ours_long, ours_run), (other_long, other_run) = _run(ours, ours_cpu), _run(other, other_cpu)
    for field in ("profile", "seed"):
        if ours_run[field] != other_run[field]:
            raise ConfigError(f"the two Table 1 runs differ in {field} ({ours_run[field]} vs {other_run[field]})")
    table = across_machines(ours_long, other_long)
    return {"ours": ours_run, "other": other_run, "rows": table.to_dict("records")}


def machine_comparison_markdown(record: dict) -> str:
    figures = record["figures"]
    ours, other = figures["ours"], figures["other"]
    table = pd.DataFrame(figures["rows"])
    moved = table[~table["every metric identical"]]
    return (
        f"Table 1 at `{ours['profile']}`, seed {ours['seed']}, from `make reproduce` on two CPUs: **ours** "
        f"(commit `{str(ours['git_commit'])[:12]}`, {ours['cpu']}) and **other** (commit "
        f"`{str(other['git_commit'])[:12]}`, {other['cpu']}), 40 scenarios per split. "
        f"{len(table) - len(moved)} of {len(table)} rows are bit for bit the same on both "
        f"({', '.join(sorted(set(table.loc[table['every metric identical'], 'method'])))}).\n\n"
        + table.round(3).to_markdown(index=False)
        + "\n"
    )

"""The force-reactive study end to end at ``smoke``: its demonstrations, a V+T trained on them, and its
cells (calm and under the lean, force measured and replaced) logged once and resumed without redoing one."""

from __future__ import annotations

import json

from safediff_core.data.index import read_generation
from safediff_core.studies.force_reactive import (
    Q1_CONDITIONS,
    evaluate_references,
    evaluate_runs,
    labelled_dataset,
    log_sensitivity,
    study_markdown,
    study_runs,
)


def test_the_study_trains_on_reactive_labels_and_logs_each_cell_once(tmp_path):
    data = labelled_dataset(tmp_path, "smoke")
    record = read_generation(data / "train")
    assert record["demonstrator"] == "reactive" and record["disturbance_kind"] == "tool_lean"
    runs = study_runs(tmp_path, "smoke", seed=0, methods=("safediff",))
    results = tmp_path / "study.json"
    rows = evaluate_runs(results, tmp_path, "smoke", runs, "reactive", "calm", 0, episodes=1, ablations=("mean",))
    cells = {(r["force_ablation"], r["condition"]) for r in rows}
    assert cells == {(None, "calm"), (None, "lean"), ("mean", "calm"), ("mean", "lean")}
    lean = next(r for r in rows if r["condition"] == "lean" and r["force_ablation"] is None)
    assert "SuR_a" in lean and lean["split"] == "val" and len(lean["commit"]) >= 40
    stamp = results.stat().st_mtime_ns
    again = evaluate_runs(results, tmp_path, "smoke", runs, "reactive", "calm", 0, episodes=1, ablations=("mean",))
    assert again == rows == json.loads(results.read_text())
    assert results.stat().st_mtime_ns == stamp, "nothing re-evaluated, nothing rewritten"
    probes = log_sensitivity(tmp_path / "sensitivity.json", runs["safediff"], "reactive", "calm", 0, episodes=1)
    assert [p["method"] for p in probes] == ["safediff", "safediff (teacher)"], "a student and its DDIM teacher"
    assert probes[0]["law_mm_per_n_constant_shift"] < probes[0]["law_mm_per_n_lean_held"] < 0
    assert probes[0]["plans"] > 0 and {"radial_lean_held", "radial_lean_released"} <= set(probes[0])
    assert probes[0]["profiles"]["lean_released"][-1] == 0.0, "one tick after the lean: the newest reading is 0"
    first = {name: Q1_CONDITIONS[name] for name in ("execute8", "grasp-40")}
    rows = evaluate_runs(
        results, tmp_path, "smoke", runs, "reactive", "calm", 0, episodes=1, ablations=(), conditions=first
    )
    assert {r["condition"] for r in rows} == {"calm", "lean", "execute8", "grasp-40"}
    assert all("SuR_a" not in r for r in rows if r["condition"] in first), "calm: one reading of success"
    rows = evaluate_references(results, tmp_path, "smoke", "val", 1, 0, methods=("oracle",))
    assert [(r["method"], r["condition"], r["train_seed"]) for r in rows[-2:]] == [
        ("oracle", "calm", None), ("oracle", "lean", None)
    ]  # fmt: skip
    markdown = study_markdown(rows, probes)
    assert (
        "the references on the same scenarios" in markdown
        and "| oracle (true arc) (privileged) | measured |  |" in markdown
    )
    assert "## The first question, calm: `val` (base seed 0)" in markdown and "| execute8 | grasp-40 |" in markdown
    assert "| SafeDiff (V+T) | mean | 0 |" in markdown and "`val` (base seed 0), reactive labels" in markdown
    assert "| safediff (teacher) | reactive | calm |" in markdown, "each sensitivity row names its labels"

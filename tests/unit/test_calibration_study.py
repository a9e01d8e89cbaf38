"""The tactile-calibration study: one row per evaluation, resumable, its table and figure."""

from __future__ import annotations

import json

import matplotlib
import pytest

from safediff_core.errors import ConfigError
from safediff_core.studies.calibration import calibration_markdown, reference_variants, run_axis
from safediff_core.task.regime import Regime

matplotlib.use("Agg")


def test_the_study_writes_a_row_per_cell_and_resumes_without_redoing_one(tmp_path):
    results = tmp_path / "study.json"
    variants = lambda value: reference_variants(("oracle", "proprio"))  # noqa: E731
    rows = run_axis("execute", (1, 8), variants, results, tmp_path / "eval", episodes=2, workers=1)
    assert [(r["value"], r["variant"]) for r in rows] == [(1, "oracle"), (1, "proprio"), (8, "oracle"), (8, "proprio")]
    assert json.loads(results.read_text()) == rows
    for row in rows:
        assert row["SuR_ci"][0] <= row["SuR"] <= row["SuR_ci"][1] and row["AHF"] > 0
    by_cell = {(r["value"], r["variant"]): r for r in rows}
    assert by_cell[8, "oracle"]["AHF"] > by_cell[1, "oracle"]["AHF"], "open-loop chunks cost the oracle force too"
    stamp = results.stat().st_mtime_ns
    assert run_axis("execute", (1, 8), variants, results, tmp_path / "eval", episodes=2, workers=1) == rows
    assert results.stat().st_mtime_ns == stamp, "nothing re-evaluated, nothing rewritten"
    markdown = calibration_markdown(rows)
    assert "| oracle |  | 100 [100, 100] / " in markdown and "execute = 8" in markdown


def test_the_study_figure_draws_every_variant(tmp_path):
    from safediff_core.viz.benchmark_plots import plot_calibration_axis

    variants = lambda value: reference_variants(("oracle",))  # noqa: E731
    rows = run_axis("execute", (1, 2), variants, tmp_path / "s.json", tmp_path / "eval", episodes=1, workers=1)
    fig = plot_calibration_axis(rows, "execute", "shipped")
    assert [line.get_label() for line in fig.axes[0].lines] == ["oracle"]


def test_a_dagger_round_under_a_push_is_a_dataset_of_its_own_run_under_that_push(tmp_path):
    from safediff_core.shipping import shipped_run
    from safediff_core.sim.disturbance import disturbance_of_kind
    from safediff_core.studies.dagger import onpolicy_config

    run = shipped_run("quick", "safediff")
    calm = onpolicy_config(tmp_path, "smoke", run)
    lean = onpolicy_config(tmp_path, "smoke", run, regime=Regime(disturbance="tool_lean"))
    assert calm.out != lean.out, "the pushed episodes never reuse the calm round's folder"
    assert calm.env_config().disturbance is None
    assert lean.env_config().disturbance == disturbance_of_kind("tool_lean")


def test_the_learner_gaps_say_whether_v_t_leads_and_whether_by_its_force():
    from safediff_core.studies.calibration import learner_gaps

    def row(variant: str, training: str, seed: int, sur: float, ahf: float) -> dict:
        method, _, ablation = variant.partition(" (force: ")
        where = {"axis": "lean_n", "value": 25, "variant": variant, "training": training, "train_seed": seed}
        return where | {"method": method, "force_ablation": ablation.rstrip(")") or None, "SuR": sur, "AHF": ahf}

    rows = [
        row("oracle", "", None, 25.0, 6.0),
        row("safediff_v", "push4", 0, 10.0, 9.0),
        row("safediff", "push4", 0, 15.0, 5.5),  # 3.5 N ahead ...
        row("safediff (force: mean)", "push4", 0, 12.0, 8.0),  # ... and its twins give back 2.5 and 3 N
        row("safediff (force: other)", "push4", 0, 12.0, 8.5),
        row("safediff_v", "push4", 1, 10.0, 9.0),
        row("safediff", "push4", 1, 12.0, 5.0),  # 4 N ahead, but a twin keeps it: the network's
        row("safediff (force: mean)", "push4", 1, 12.0, 5.5),
        row("safediff (force: other)", "push4", 1, 12.0, 8.0),
        row("safediff", "shipped", 0, 12.0, 5.0),  # no V: no pair
    ]
    gaps = learner_gaps(rows, "lean_n", 25).set_index("seed")
    assert list(gaps.index) == [0, 1] and (gaps["training"] == "push4").all()
    assert gaps.loc[0, "AHF lead (N)"] == 3.5 and gaps.loc[0, "leads"] and gaps.loc[0, "by force"]
    assert gaps.loc[1, "leads"] and not gaps.loc[1, "by force"]
    assert learner_gaps(rows, "lean_n", 10).empty


def test_a_resumed_axis_asked_for_other_scenarios_is_refused_and_keeps_its_rows(tmp_path):
    variants = lambda _value: reference_variants(("oracle",))  # noqa: E731
    results = tmp_path / "study.json"
    rows = run_axis("execute", (1,), variants, results, tmp_path / "eval", episodes=2, workers=1)
    written = results.read_text()
    with pytest.raises(ConfigError, match="measured with episodes 2, not episodes 3"):
        run_axis("execute", (1,), variants, results, tmp_path / "eval", episodes=3, workers=1)
    with pytest.raises(ConfigError, match="measured with scenario_seed 0, not scenario_seed 5"):
        run_axis("execute", (1,), variants, results, tmp_path / "eval", episodes=2, seed=5, workers=1)
    assert results.read_text() == written and rows[0]["scenario_seed"] == 0

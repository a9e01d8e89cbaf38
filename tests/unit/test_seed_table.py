"""The seed table: aggregation across training seeds on hand-made rows, and a resumable run."""

from __future__ import annotations

import json

import pytest

from safediff_core.studies.seed_table import (
    REPORTED,
    SeedTableConfig,
    row_key,
    run_seed_table,
    seed_gaps,
    seed_table_markdown,
    seed_table_summary,
)

MACHINE = {"processor": "x86_64", "cpu_count": 2}


def _row(method: str, seed: int | None, split: str, sur: float, ahf: float) -> dict:
    scores = {key: 50.0 for key in REPORTED} | {"SuR": sur, "AHF": ahf}
    return {
        "key": row_key(method, seed, split),
        "method": method,
        "seed": seed,
        "split": split,
        "profile": "full",
        "episodes": 150,
        "scenario_seed": 0,
        "failed_episodes": 0,
        **scores,
        **{f"{key}_ci": [value - 1, value + 1] for key, value in scores.items()},
        "eval_seconds": 1.0,
        "commit": "0123456789abcdef",
        "machine": MACHINE,
    }


ROWS = [
    _row("oracle", None, "test_unseen", 100.0, 1.0),
    *(_row("safediff", s, "test_unseen", sur, 4.0 + s) for s, sur in enumerate((90.0, 80.0, 70.0))),
    *(_row("safediff_v", s, "test_unseen", sur, 5.0) for s, sur in enumerate((60.0, 85.0, 40.0))),
]


def test_the_summary_is_the_mean_and_range_over_training_seeds():
    summary = seed_table_summary(ROWS).loc["test_unseen"]
    assert summary.loc["safediff", ("SuR", "mean")] == pytest.approx(80.0)
    assert summary.loc["safediff", ("SuR", "min")] == 70.0 and summary.loc["safediff", ("SuR", "max")] == 90.0
    assert summary.loc["safediff", ("AHF", "mean")] == pytest.approx(5.0)
    assert summary.loc["safediff", ("seeds", "")] == 3
    assert summary.loc["oracle", ("seeds", "")] == 0, "a non-learned method has no training seed"


def test_the_gap_pairs_seed_i_with_seed_i():
    gaps = seed_gaps(ROWS, "safediff", "safediff_v", "test_unseen")
    assert gaps["gap"].tolist() == [30.0, -5.0, 30.0]


def test_the_markdown_shows_the_spread_and_the_papers_numbers_labelled():
    text = seed_table_markdown(ROWS)
    assert "80.0 (70.0-90.0)" in text
    assert "81.0 / 5.08" in text and "the paper's" in text
    assert "| 1 | 80.0 | 85.0 | -5.0 |" in text


def test_the_plot_has_a_panel_per_split_and_metric_and_a_dot_per_seed():
    from safediff_core.viz.benchmark_plots import plot_seed_table

    fig = plot_seed_table(ROWS)
    sur = fig.axes[0]
    assert len(fig.axes) == 2 and sur.get_title() == "SuR · test_unseen"
    assert len(sur.patches) == 3, "one bar (the mean over seeds) per method"
    dots = [line for line in sur.lines if line.get_marker() == "o"]
    assert len(dots) == 7


def test_a_seed_table_resumes_without_redoing_an_evaluation(tmp_path, monkeypatch):
    config = SeedTableConfig("smoke", methods=("oracle",), episodes=2)
    results = tmp_path / "table.json"
    rows = run_seed_table(config, tmp_path / "artifacts", results, progress=False)
    assert [r["key"] for r in rows] == ["oracle-test_seen", "oracle-test_unseen"]
    assert json.loads(results.read_text()) == json.loads(json.dumps(rows))

    import safediff_core.studies.seed_table as module

    monkeypatch.setattr(module, "evaluate_once", lambda *a, **k: pytest.fail("re-evaluated a finished row"))
    assert run_seed_table(config, tmp_path / "artifacts", results, progress=False) == json.loads(results.read_text())


def test_the_committed_full_table_covers_every_method_seed_and_split():
    from safediff_core.studies.seed_table import committed_seed_table
    from safediff_core.task.methods import learned_methods, reference_methods
    from safediff_core.task.profiles import get_profile
    from safediff_core.task.splits import TEST_SPLITS

    rows = committed_seed_table("full")
    assert rows is not None, "benchmarks/results/seed_table_full.json is what README and notebook 04 cite"
    keys = {r["key"] for r in rows}
    seeds = get_profile("full").train_seeds
    expected = {row_key(m, None, s) for m in reference_methods() for s in TEST_SPLITS}
    expected |= {row_key(m, seed, s) for m in learned_methods() for seed in seeds for s in TEST_SPLITS}
    assert keys == expected
    assert all(r["episodes"] == get_profile("full").eval_episodes and r["failed_episodes"] == 0 for r in rows)


def test_a_disturbed_table_runs_v_t_ablated_beside_each_seed_and_refuses_a_bad_field():
    from safediff_core.errors import ConfigError
    from safediff_core.studies.seed_table import seed_table_path

    config = SeedTableConfig("full", methods=("oracle", "safediff"), seeds=(0, 1), force_ablations=("mean",))
    assert config.units() == [
        ("oracle", None, None),
        ("safediff", 0, None),
        ("safediff", 0, "mean"),
        ("safediff", 1, None),
        ("safediff", 1, "mean"),
    ]
    assert seed_table_path("full", disturbance_kind="tool_lean").name == "seed_table_full_tool_lean.json"
    with pytest.raises(ConfigError, match="SeedTableConfig.force_ablations"):
        SeedTableConfig(force_ablations=("nope",))
    with pytest.raises(ConfigError, match="SeedTableConfig.disturbance_kind"):
        SeedTableConfig(disturbance_kind="earthquake")


def test_a_disturbed_table_shows_both_readings_the_ablated_rows_and_no_paper_column():
    lean = [r | {"disturbance_kind": "tool_lean", "SuR_a": r["SuR"] - 10.0, "SuR_a_ci": [0.0, 1.0]} for r in ROWS]
    ablated = [
        _row("safediff", s, "test_unseen", 60.0, 5.0)
        | {"key": row_key("safediff", s, "test_unseen", "mean"), "force_ablation": "mean"}
        | {"disturbance_kind": "tool_lean", "SuR_a": 50.0, "SuR_a_ci": [0.0, 1.0]}
        for s in range(3)
    ]
    summary = seed_table_summary(lean + ablated).loc["test_unseen"]
    assert summary.loc["safediff:mean", ("SuR", "mean")] == 60.0 and summary.loc["safediff", ("SuR", "mean")] == 80.0
    assert summary.loc["safediff", ("SuR_a", "mean")] == pytest.approx(70.0)
    text = seed_table_markdown(lean + ablated)
    assert "`tool_lean` disturbance" in text and "SuR (a)" in text and "SafeDiff (V+T) (force: mean)" in text
    assert "paper" not in text, "the paper's Table 1 is calm: none of its numbers beside disturbed rows"
    assert "| 1 | 80.0 | 85.0 | -5.0 |" in text, "the V+T - V gaps pair the measured-force rows only"


def test_the_disturbed_plot_draws_v_t_ablated_as_bars_of_their_own_without_the_papers_ticks():
    from safediff_core.viz.benchmark_plots import plot_seed_table

    lean = [r | {"disturbance_kind": "tool_lean"} for r in ROWS]
    ablated = [
        _row("safediff", s, "test_unseen", 60.0, 5.0)
        | {"key": row_key("safediff", s, "test_unseen", "other"), "force_ablation": "other"}
        | {"disturbance_kind": "tool_lean"}
        for s in range(3)
    ]
    fig = plot_seed_table(lean + ablated)
    sur = fig.axes[0]
    assert len(sur.patches) == 4, "oracle, V+T, V and V+T with another episode's force"
    assert "force other" in " ".join(t.get_text() for t in sur.get_xticklabels())
    from matplotlib.collections import PathCollection

    assert not [c for c in sur.collections if isinstance(c, PathCollection)], "no paper ticks"
    assert "paper" not in " ".join(t.get_text() for t in fig.legends[0].get_texts())

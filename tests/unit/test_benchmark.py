"""Bootstrap intervals and generated claims on hand-made traces."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from test_metrics import make_trace

from safediff_core.studies.table1 import benchmark_table, bootstrap_intervals, claims_table, wide_with_intervals
from safediff_core.task.metrics import metrics_from_episodes, metrics_over_draws, summarize_episodes


def traces_of(harmful_levels: list[float], angle: float = 40.0) -> pd.DataFrame:
    return pd.concat([make_trace(i, [h] * 10, angle) for i, h in enumerate(harmful_levels)], ignore_index=True)


def test_identical_episodes_give_a_zero_width_interval():
    ci = bootstrap_intervals(traces_of([4.0] * 6), resamples=200).set_index("metric")
    assert ci.loc["AHF", "value"] == ci.loc["AHF", "low"] == ci.loc["AHF", "high"] == 4.0
    assert ci.loc["SuR", "value"] == 100.0 and ci.loc["SaR95@5", "value"] == 100.0


def test_interval_contains_the_value_and_widens_with_spread():
    narrow = bootstrap_intervals(traces_of([4.0, 4.5, 5.0, 5.5] * 3), resamples=500).set_index("metric")
    wide = bootstrap_intervals(traces_of([1.0, 4.0, 9.0, 16.0] * 3), resamples=500).set_index("metric")
    for ci in (narrow, wide):
        assert ci.loc["AHF", "low"] <= ci.loc["AHF", "value"] <= ci.loc["AHF", "high"]
    assert (wide.loc["AHF", "high"] - wide.loc["AHF", "low"]) > 3 * (
        narrow.loc["AHF", "high"] - narrow.loc["AHF", "low"]
    )


def test_claims_say_clearly_only_when_intervals_separate():
    traces = {
        ("safediff", "test_unseen"): traces_of([2.0, 2.5, 3.0] * 4),
        ("safediff_v", "test_unseen"): traces_of([8.0, 9.0, 10.0] * 4),
        ("shf", "test_unseen"): traces_of([1.0, 3.0, 4.0] * 4),
    }
    claims = claims_table(benchmark_table(traces, resamples=300), learned_baselines=("shf",)).set_index("claim")
    versus_v = claims[claims.index.str.contains("lower AHF than SafeDiff \\(V\\)")].iloc[0]
    versus_shf = claims[claims.index.str.contains("lower AHF than See-Hear-Feel")].iloc[0]
    assert versus_v["holds"] and versus_v["clearly (95% CIs apart)"]
    assert versus_shf["holds"] and not versus_shf["clearly (95% CIs apart)"]  # 2.5 vs 2.67, overlapping


def test_a_claim_that_notebooks_03_and_04_both_check_counts_once(tmp_path):
    from safediff_core.studies.report import claims_summary
    from safediff_core.studies.table1 import q1_claims

    levels = {"safediff": 2.0, "safediff_v": 3.0, "geometric": 9.0, "shf": 1.0}
    traces = {(m, "test_unseen"): traces_of([level] * 4) for m, level in levels.items()}
    long = benchmark_table(traces, resamples=50)
    q1_claims(long).to_csv(tmp_path / "03_claims.csv", index=False)
    claims_table(long, learned_baselines=("shf",)).to_csv(tmp_path / "04_claims.csv", index=False)
    summary = claims_summary(tmp_path)
    # 04: V+T vs V and vs SHF on AHF and SuR (4); 03 adds only the geometric planner (1).
    assert len(summary) == 5 and summary["claim"].is_unique
    assert summary["claim"].str.contains("geometric").sum() == 1
    assert summary["source"].tolist() == ["04_claims.csv"] * 4 + ["03_claims.csv"]


def test_wide_table_shows_value_and_interval():
    table = wide_with_intervals(benchmark_table({("oracle", "test_seen"): traces_of([1.0] * 3)}, resamples=50))
    assert table.loc[0, "AHF"] == "1.00 [1.00, 1.00]" and list(table.columns[:2]) == ["split", "method"]
    assert np.all(
        table.columns[2:] == ["SuR", "AHF", "MHF", "SaR95@5", "SaR80@5", "SaR95@10", "SaR80@10", "SaR95@15", "SaR80@15"]
    )


def test_recovery_time_counts_from_the_onset_until_back_under_the_threshold():
    from safediff_core.studies.disturbance import recovery_times

    t = np.round(np.arange(1, 31) * 0.1, 1)  # 0.1 .. 3.0 s
    harmful = np.full(t.shape, 2.0)
    harmful[(t > 1.0) & (t <= 1.3)] = 12.0  # impulse at 1.0 s: above 5 N for 0.3 s, back at 1.4 s
    harmful[t > 2.0] = 9.0  # impulse at 2.0 s: never back under 5 N before the episode ends
    trace = pd.DataFrame({"episode": 0, "t": t, "harmful_force": harmful})
    rec = recovery_times(trace, np.array([0.5, 1.0, 2.0, 5.0]), threshold_n=5.0).set_index("onset_s")
    assert rec.loc[0.5, "recovery_s"] == 0.0
    assert rec.loc[1.0, "recovery_s"] == pytest.approx(0.4)
    assert np.isnan(rec.loc[2.0, "recovery_s"])
    assert 5.0 not in rec.index  # after the episode ended


def test_disturbance_onsets_follow_the_period():
    from safediff_core.sim.env import DisturbanceConfig

    assert np.allclose(DisturbanceConfig(frequency_hz=1.5).onsets(2.1), [2 / 3, 4 / 3, 2.0])


def test_each_resample_scores_what_the_episode_metrics_give_on_its_episodes():
    traces = pd.concat(
        [make_trace(0, [1.0] * 19 + [6.0], 40.0), make_trace(1, [4.0] * 10 + [8.0] * 10, 35.0)]
        + [make_trace(2, [25.0] * 5, 40.0), make_trace(3, [1.0] * 5, 20.0)],
        ignore_index=True,
    )
    episodes = summarize_episodes(traces)
    draws = np.array([[0, 1, 2, 3], [0, 0, 1, 1], [2, 3, 3, 2]])  # all, two successes twice, no success
    resampled = metrics_over_draws(episodes, draws)
    for row, draw in enumerate(draws):
        direct = metrics_from_episodes(episodes.iloc[draw])
        for key, values in resampled.items():
            np.testing.assert_equal(values[row], direct[key], err_msg=f"{key}, draw {draw}")
    assert np.isnan(resampled["SaR95@5"][2]), "no success in the draw: SaR is undefined"


def test_the_success_rule_exempts_forces_during_impulses_only():
    from safediff_core.studies.disturbance import success_rule_table

    trace = make_trace(0, [2.0] * 8 + [30.0, 30.0] + [3.0] * 10, 40.0)  # 30 N only while pushed
    trace["disturbed"] = [False] * 8 + [True, True] + [False] * 10
    row = success_rule_table({"safediff": trace}).iloc[0]
    assert row["SuR, impulses exempt (%)"] == 100.0 and row["SuR, strict (%)"] == 0.0
    assert row["mean peak during impulses (N)"] == 30.0 and row["mean peak between impulses (N)"] == 3.0
    assert row["states during impulses (%)"] == 10.0


def test_the_q2_verdict_needs_the_lowest_disturbed_force_and_the_best_success():
    from safediff_core.studies.disturbance import q2_reading
    from safediff_core.task.methods import LEARNED_METHODS, REFERENCE_METHODS

    def long(ahf: dict[str, float], sur: dict[str, float]) -> pd.DataFrame:
        rows = []
        for m in (*REFERENCE_METHODS, *LEARNED_METHODS):
            for split in ("calm", "disturbed"):
                rows += [
                    {"method": m, "split": split, "metric": "AHF", "value": ahf.get(m, 6.0)},
                    {"method": m, "split": split, "metric": "SuR", "value": sur.get(m, 80.0)},
                ]
        return pd.DataFrame(rows)

    recovery = {m: pd.DataFrame({"recovery_s": [0.2, np.nan]}) for m in (*REFERENCE_METHODS, *LEARNED_METHODS)}
    best = q2_reading(long({"safediff": 3.0}, {"safediff": 90.0}), recovery)
    assert best.holds and best.learned_rank[0] == "safediff" and best.never_recovered["safediff"] == 50.0
    assert "holds among the learned methods" in best.markdown()
    assert not q2_reading(long({"safediff": 3.0}, {"safediff": 70.0}), recovery).holds  # opens the door less
    assert not q2_reading(long({"safediff": 7.0}, {"safediff": 90.0}), recovery).holds  # more force
    assert "does not hold" in q2_reading(long({"safediff": 7.0}, {}), recovery).markdown()

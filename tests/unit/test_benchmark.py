"""Bootstrap intervals and generated claims on hand-made traces."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from test_metrics import make_trace

from safediff_core.studies.table1 import (
    across_machines,
    benchmark_table,
    bootstrap_intervals,
    claims_table,
    wide_with_intervals,
)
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


def test_a_claim_is_clear_when_its_paired_interval_is_even_where_the_two_intervals_overlap():
    from safediff_core.studies.table1 import CLEARLY

    doors = [2.0, 4.0, 9.0, 16.0] * 3  # how hard each scenario is, shared by every method
    traces = {
        ("safediff", "test_unseen"): traces_of([d - 0.5 for d in doors]),  # 0.5 N lower on every scenario
        ("safediff_v", "test_unseen"): traces_of(doors),
        ("shf", "test_unseen"): traces_of([d + (1.0 if i % 2 else -1.0) - 0.45 for i, d in enumerate(doors)]),
    }
    long = benchmark_table(traces, resamples=300)
    value = long.set_index(["method", "split", "metric"])
    ours, theirs = value.loc[("safediff", "test_unseen", "AHF")], value.loc[("safediff_v", "test_unseen", "AHF")]
    assert ours["high"] > theirs["low"], "the two methods' own intervals overlap"
    claims = claims_table(long, traces, learned_baselines=("shf",)).set_index("claim")
    versus_v = claims[claims.index.str.contains("lower AHF than SafeDiff \\(V\\)")].iloc[0]
    versus_shf = claims[claims.index.str.contains("lower AHF than See-Hear-Feel")].iloc[0]
    assert versus_v["holds"] and versus_v[CLEARLY], "paired, 0.5 N on every scenario is clear"
    assert versus_v["difference [95% CI]"] == "-0.50 [-0.50, -0.50]"
    assert versus_shf["holds"] and not versus_shf[CLEARLY], "0.05 N lower on average, +-1 N per scenario: not clear"


def test_a_claim_that_notebooks_03_and_04_both_check_counts_once(tmp_path):
    from safediff_core.studies.report import claims_summary
    from safediff_core.studies.table1 import q1_claims

    levels = {"safediff": 2.0, "safediff_v": 3.0, "geometric": 9.0, "shf": 1.0}
    traces = {(m, "test_unseen"): traces_of([level] * 4) for m, level in levels.items()}
    long = benchmark_table(traces, resamples=50)
    q1_claims(long, traces).to_csv(tmp_path / "03_claims.csv", index=False)
    claims_table(long, traces, learned_baselines=("shf",)).to_csv(tmp_path / "04_claims.csv", index=False)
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


def test_recovery_counts_from_the_push_end_until_back_near_the_pre_push_level():
    from safediff_core.sim.disturbance import DisturbanceConfig
    from safediff_core.studies.disturbance import recovery_times

    push = DisturbanceConfig(frequency_hz=1.0, duration_s=0.3)  # pushes at 1, 2, 3 s, each 0.3 s
    t = np.round(np.arange(1, 36) * 0.1, 1)  # 0.1 .. 3.5 s
    harmful = np.full(t.shape, 4.0)  # a method whose calm force sits at 4 N
    harmful[(t > 1.0) & (t <= 1.5)] = 15.0  # back within 2 N of 4 N at 1.6 s: 0.3 s after the end
    harmful[(t > 2.0) & (t <= 2.3)] = 15.0  # back at once at the end (2.4 s after the 2.3 s end)
    harmful[t > 3.0] = 6.5  # 2.5 N above its level until the episode ends: never
    rec = recovery_times(pd.DataFrame({"episode": 0, "t": t, "harmful_force": harmful}), push).set_index("push")
    assert rec["level_n"].eq(4.0).all()
    assert rec.loc[0, "recovery_s"] == pytest.approx(0.3)
    assert rec.loc[1, "recovery_s"] == pytest.approx(0.1)  # the first state after 2.3 s is at 2.4 s
    assert np.isnan(rec.loc[2, "recovery_s"])
    lower = harmful.copy()
    lower[t > 3.0] = 0.5  # below its own level: recovered
    assert (
        recovery_times(pd.DataFrame({"episode": 0, "t": t, "harmful_force": lower}), push)["recovery_s"].iloc[2] == 0.0
    )


def test_a_push_still_felt_at_the_next_one_is_never_recovered_and_one_past_the_episode_is_skipped():
    from safediff_core.sim.disturbance import DisturbanceConfig
    from safediff_core.studies.disturbance import recovery_times

    push = DisturbanceConfig(frequency_hz=1.0, duration_s=0.3)
    t = np.round(np.arange(1, 23) * 0.1, 1)  # 0.1 .. 2.2 s: the second push ends after the episode
    harmful = np.where(t > 1.0, 9.0, 1.0)
    rec = recovery_times(pd.DataFrame({"episode": 0, "t": t, "harmful_force": harmful}), push)
    assert rec["push"].tolist() == [0] and np.isnan(rec["recovery_s"].iloc[0])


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


def test_the_success_rule_table_shows_both_readings_and_where_the_peaks_are():
    from safediff_core.studies.disturbance import success_rule_table

    trace = make_trace(0, [2.0] * 8 + [30.0, 12.0] + [3.0] * 10, 40.0)  # 30 N in the push's first tick only
    trace["disturbed"] = [False] * 8 + [True, True] + [False] * 10
    trace["peak_exempt"] = [False] * 8 + [True, False] + [False] * 10
    row = success_rule_table({"safediff": trace}).iloc[0]
    assert row["SuR (b), first tick exempt (%)"] == 100.0 and row["SuR (a), every state (%)"] == 0.0
    assert row["mean peak, exempt states (N)"] == 30.0 and row["mean peak, other states (N)"] == 12.0
    assert row["states exempt (%)"] == 5.0


def test_the_q2_reading_asks_whether_the_push_poses_the_question_and_whether_v_t_answers_it():
    from safediff_core.studies.disturbance import q2_reading
    from safediff_core.task.methods import learned_methods, reference_methods

    def long(ahf: dict[str, float], sur: dict[str, float]) -> pd.DataFrame:
        rows = []
        for m in (*reference_methods(), *learned_methods()):
            for split in ("calm", "disturbed"):
                rows += [
                    {"method": m, "split": split, "metric": "AHF", "value": ahf.get(m, 6.0)},
                    {"method": m, "split": split, "metric": "SuR", "value": sur.get(m, 80.0)},
                ]
        return pd.DataFrame(rows)

    recovery = {m: pd.DataFrame({"recovery_s": [0.2, np.nan]}) for m in (*reference_methods(), *learned_methods())}
    best = q2_reading(long({"safediff": 2.9, "oracle": 9.0}, {"safediff": 90.0, "oracle": 20.0}), recovery)
    assert best.holds and best.posed and best.answered and best.learned_rank[0] == "safediff"
    assert best.never_recovered["safediff"] == 50.0
    assert "holds among the learned methods" in best.markdown() and "ahead of V by the bar" in best.markdown()
    near = q2_reading(long({"safediff": 3.1, "safediff_v": 6.0}, {"safediff": 99.0, "safediff_v": 80.0}), recovery)
    assert near.holds and not near.answered, "19 SuR points and 2.9 N ahead of V miss the bar"
    assert not near.posed, "admittance and oracle alike: the push does not pose the question"
    assert not q2_reading(long({"safediff": 3.0}, {"safediff": 70.0}), recovery).holds  # opens the door less
    assert not q2_reading(long({"safediff": 7.0}, {"safediff": 90.0}), recovery).holds  # more force
    assert "does not hold" in q2_reading(long({"safediff": 7.0}, {}), recovery).markdown()
    assert "reading (a)" not in best.markdown(), "no reading (a) in the table: nothing said of it"
    from safediff_core.studies.disturbance import STRICT_SUR

    strict = long({}, {"admittance": 100.0, "oracle": 29.0})
    strict_a = long({}, {"admittance": 39.0, "oracle": 29.0}).query("metric == 'SuR'").assign(metric=STRICT_SUR)
    reading = q2_reading(pd.concat([strict, strict_a], ignore_index=True), recovery)
    assert reading.posed and "leads the oracle by 10 SuR points, below the 15-point bar" in reading.markdown()


def test_two_machines_tables_side_by_side_name_the_rows_that_moved():
    rows = [
        ("oracle", "test_unseen", "SuR", 100.0),
        ("oracle", "test_unseen", "AHF", 1.01),
        ("oracle", "test_unseen", "SaR95@5", math.nan),
        ("safediff", "test_unseen", "SuR", 100.0),
        ("safediff", "test_unseen", "AHF", 3.78),
        ("safediff", "test_unseen", "SaR95@5", 12.5),
    ]
    ours = pd.DataFrame(rows, columns=["method", "split", "metric", "value"])
    other = ours.copy()
    other.loc[3, "value"], other.loc[4, "value"], other.loc[5, "value"] = 95.0, 3.83, 18.4
    table = across_machines(ours, other).set_index("method")
    assert table.loc["oracle", "every metric identical"]  # a NaN on both machines is no difference
    assert not table.loc["safediff", "every metric identical"]
    assert table.loc["safediff", "SuR diff"] == -5.0
    assert abs(table.loc["safediff", "AHF diff"] - 0.05) < 1e-12
    assert "SaR95@5 ours" not in table.columns

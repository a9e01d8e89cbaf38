"""The paper's metrics on hand-made traces whose answers we know."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from safediff_core.task.metrics import MetricsConfig, compute_metrics, safe_fraction, summarize_episodes


def make_trace(episode: int, harmful: list[float], final_angle: float, failure: str = "") -> pd.DataFrame:
    n = len(harmful)
    angles = [final_angle * (i + 1) / n for i in range(n)]
    return pd.DataFrame(
        {"episode": episode, "step": range(n), "door_angle_deg": angles, "harmful_force": harmful, "failure": failure}
    )


def test_safe_fraction_counts_states_at_or_below_threshold():
    assert safe_fraction([1.0, 5.0, 5.1, 9.0], 5.0) == 0.5
    with pytest.raises(ValueError):
        safe_fraction([], 5.0)


def test_metrics_on_known_episodes():
    traces = pd.concat(
        [
            make_trace(0, [1.0] * 19 + [6.0], 40.0),  # success; 95% <= 5 N -> safe at 95@5
            make_trace(1, [4.0] * 10 + [8.0] * 10, 35.0),  # success; 50% <= 5 N -> unsafe at 80@5, safe @10
            make_trace(2, [25.0] * 5, 40.0),  # peak 25 N > 20 N: failure
            make_trace(3, [1.0] * 5, 20.0),  # door not past 30 degrees: failure
        ]
    )
    m = compute_metrics(traces)
    assert m["episodes"] == 4
    assert m["SuR"] == pytest.approx(50.0)
    assert m["AHF"] == pytest.approx((1.25 + 6.0 + 25.0 + 1.0) / 4)
    assert m["MHF"] == pytest.approx((6.0 + 8.0 + 25.0 + 1.0) / 4)
    assert m["SaR95@5"] == pytest.approx(50.0)  # episode 0 only, of the two successes
    assert m["SaR80@5"] == pytest.approx(50.0)
    assert m["SaR95@10"] == pytest.approx(100.0)
    assert m["SaR80@15"] == pytest.approx(100.0)


def test_peak_at_exactly_the_limit_is_not_a_success():
    m = compute_metrics(make_trace(0, [20.0, 1.0], 40.0))
    assert m["SuR"] == 0.0


def test_physics_failure_is_never_a_success():
    m = compute_metrics(make_trace(0, [1.0, 1.0], 40.0, failure="physics: grasp constraint violated"))
    assert m["SuR"] == 0.0


def test_impulse_states_are_exempt_from_the_peak_criterion_only():
    trace = make_trace(0, [2.0, 90.0, 3.0, 2.0], 40.0)
    trace["disturbed"] = [False, True, False, False]
    m = compute_metrics(trace)
    assert m["SuR"] == 100.0, "the 90 N was sampled during an impulse"
    assert m["MHF"] == 90.0 and m["AHF"] == pytest.approx(97.0 / 4), "the forces still count everywhere else"
    assert m["SaR95@5"] == 0.0 and m["SaR80@5"] == 0.0, "3 of 4 states <= 5 N: under 80%"
    assert compute_metrics(trace, MetricsConfig(impulse_exempt=False))["SuR"] == 0.0, "the strict reading"
    trace["disturbed"] = [False, False, True, False]
    assert compute_metrics(trace)["SuR"] == 0.0, "a 90 N outside the impulse fails the episode"


def test_no_successful_episode_gives_undefined_sar():
    m = compute_metrics(make_trace(0, [30.0, 30.0], 40.0))
    assert m["SuR"] == 0.0
    assert math.isnan(m["SaR95@5"]) and math.isnan(m["SaR80@10"])
    assert m["AHF"] == pytest.approx(30.0)


def test_empty_set_is_an_error_not_a_number():
    with pytest.raises(ValueError, match="no episodes"):
        compute_metrics(pd.DataFrame(columns=["episode", "door_angle_deg", "harmful_force"]))


def test_bad_traces_are_refused_with_a_clear_message():
    with pytest.raises(ValueError, match="lacks column"):
        compute_metrics(pd.DataFrame({"episode": [0], "harmful_force": [1.0]}))
    bad = make_trace(7, [1.0, float("nan")], 40.0)
    with pytest.raises(ValueError, match=r"non-finite harmful force in episode\(s\) \[7\]"):
        compute_metrics(bad)


def test_custom_thresholds():
    config = MetricsConfig(thresholds_n=(2.0,), safe_fractions=(50,))
    m = compute_metrics(make_trace(0, [1.0, 3.0], 40.0), config)
    assert m["SaR50@2"] == 100.0
    summary = summarize_episodes(make_trace(0, [1.0, 3.0], 40.0), config)
    assert summary["safe_fraction@2"].iloc[0] == 0.5


def test_selection_cost_weighs_force_and_opening_on_one_scale():
    """A much lower force beats one more success (the old rule, SuR first, picked the other), a door left
    closed costs the force limit, and the cost is the AHF when every door opens."""
    from safediff_core.task.metrics import selection_cost

    def rollouts(episodes):
        """Each episode: (harmful force per tick, final angle); the door is halfway at the first tick."""
        rows = []
        for episode, (forces, final) in enumerate(episodes):
            angles = [final / 2] * (len(forces) - 1) + [final]
            rows += [
                {"episode": episode, "door_angle_deg": a, "harmful_force": f}
                for f, a in zip(forces, angles, strict=True)
            ]
        return pd.DataFrame(rows)

    lucky = rollouts([((13.8, 13.8), 40.0)] * 4)  # SuR 100 %, AHF 13.8 N
    calm = rollouts([((2.0, 13.0), 40.0)] * 3 + [((2.0, 25.0), 40.0)])  # SuR 75 %, AHF 9.0 N
    stuck = rollouts([((0.5, 0.5), 40.0)] * 2 + [((0.5, 0.5), 10.0)] * 2)
    assert compute_metrics(lucky)["SuR"] > compute_metrics(calm)["SuR"]
    assert selection_cost(calm) == pytest.approx(9.0)
    assert selection_cost(calm) < selection_cost(lucky)
    assert selection_cost(stuck) == pytest.approx(0.5 + 20.0 * 0.5)

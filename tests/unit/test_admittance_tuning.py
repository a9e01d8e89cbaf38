"""Tuning the admittance planner under a push: the choice on hand-made rows and one real row."""

from __future__ import annotations

import pytest

from safediff_core.errors import ConfigError
from safediff_core.studies.admittance_tuning import best_gains, gains_markdown, score_gains


def _row(gain: float, leak: float, split: str, sur_b: float, ahf: float) -> dict:
    return {
        "gain": gain,
        "leak": leak,
        "split": split,
        "SuR_a": 10.0,
        "SuR_a_ci": [0.0, 20.0],
        "SuR": sur_b,
        "SuR_ci": [sur_b - 5, sur_b + 5],
        "AHF": ahf,
        "AHF_ci": [ahf - 1, ahf + 1],
        "MHF": 20.0,
        "MHF_ci": [19.0, 21.0],
        "commit": "0123456789ab",
    }


def test_the_choice_is_the_best_success_on_val_then_the_lowest_force_and_never_a_test_row():
    rows = [
        _row(0.5, 0.02, "val", 100.0, 7.0),
        _row(1.0, 0.3, "val", 100.0, 5.0),
        _row(0.8, 0.1, "val", 90.0, 4.0),
        _row(0.2, 0.5, "test_unseen", 100.0, 1.0),
    ]
    assert best_gains(rows) == (1.0, 0.3)
    assert "| test_unseen | 0.2 | 0.5 |" in gains_markdown(rows)


def test_a_scored_pair_reports_both_readings_with_intervals():
    row = score_gains(0.5, 0.02, "val", episodes=1)
    assert set(row) == {f"{k}{s}" for k in ("SuR_a", "SuR", "AHF", "MHF") for s in ("", "_ci")}
    assert row["SuR"] >= row["SuR_a"], "exempting states can only help success"
    assert row["AHF_ci"][0] <= row["AHF"] <= row["AHF_ci"][1]
    with pytest.raises(ConfigError, match="gain"):
        score_gains(1.5, 0.02, "val", episodes=1)

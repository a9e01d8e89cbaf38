"""The Table 2 protocol's arithmetic on hand-made numbers: the shift is measured on the same door."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from safediff_core.studies.table2 import ABLATION_CONDITIONS, _recovery_words, shift_and_recovery

NONE, ALL = ABLATION_CONDITIONS[0][0], ABLATION_CONDITIONS[-1][0]


def _rows(recipe, condition, ahf, sur, width=0.5):
    where = {"recipe": recipe, "condition": condition}
    return [
        {**where, "metric": "AHF", "value": ahf, "low": ahf - width, "high": ahf + width},
        {**where, "metric": "SuR", "value": sur, "low": sur - 5, "high": sur + 5},
    ]


def test_drop_is_against_the_same_door_and_recovery_is_a_share_of_it():
    ablation = pd.DataFrame(
        _rows("haptic_act_sim", NONE, 4.0, 95)
        + _rows("haptic_act_sim", ALL, 8.0, 45)
        + _rows("haptic_act_sim_real20", ALL, 5.0, 85)
        + _rows("safediff_sim", NONE, 16.0, 5, width=4)
        + _rows("safediff_sim", ALL, 15.0, 10, width=4)
        + _rows("safediff_sim_real20", ALL, 15.5, 0, width=4)
    )
    # the main simulator's other doors are harder than the proxy door: a comparison with them would hide the drop
    home = {"haptic_act_sim": {"AHF": 8.0, "SuR": 60.0}, "safediff_sim": {"AHF": 14.0, "SuR": 12.5}}
    out = shift_and_recovery(ablation, home).set_index(["model", "metric"])
    act = out.loc[("haptic_act", "AHF")]
    assert act["drop"] == pytest.approx(4.0) and act["drop clear of the intervals"]
    assert act["recovered"] == pytest.approx(3.0) and act["recovered share"] == pytest.approx(0.75)
    assert out.loc[("haptic_act", "SuR"), "drop"] == pytest.approx(50.0)
    assert out.loc[("haptic_act", "SuR"), "recovered share"] == pytest.approx(0.8)
    vt = out.loc[("safediff", "AHF")]
    assert vt["drop"] == pytest.approx(-1.0) and not vt["drop clear of the intervals"]
    assert math.isnan(vt["recovered share"]), "no drop, nothing to recover"


def test_the_reading_gives_a_recovered_share_only_of_a_clear_drop():
    def ahf(drop: float, clear: bool, recovered: float) -> pd.Series:
        share = recovered / drop if drop > 0 else float("nan")
        return pd.Series(
            {"drop": drop, "drop clear of the intervals": clear, "recovered": recovered, "recovered share": share}
        )

    assert _recovery_words(ahf(4.0, True, 3.0)) == ", 75% of the AHF drop recovered."
    within = _recovery_words(ahf(0.43, False, 2.08))
    assert "%" not in within and "2.08 N below the zero-shot model" in within and "within the intervals" in within
    assert "there was no drop to recover" in _recovery_words(ahf(-0.5, False, -0.3))

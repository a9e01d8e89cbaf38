"""The sampler study's paired comparison on hand-made traces whose differences we know."""

from __future__ import annotations

import pandas as pd
import pytest
from test_metrics import make_trace

from safediff_core.studies.samplers import NON_INFERIORITY, non_inferior, paired_differences


def traces(harmful: list[float], opened: list[bool]) -> pd.DataFrame:
    """One episode per entry: a constant harmful force, the door past 30 degrees or not."""
    return pd.concat(
        [make_trace(i, [f] * 10, 40.0 if ok else 10.0) for i, (f, ok) in enumerate(zip(harmful, opened, strict=True))]
    )


def test_paired_differences_are_the_entrys_metrics_minus_the_references():
    reference = traces([2.0, 3.0, 4.0, 5.0], [True, True, True, True])
    entry = traces([2.5, 3.5, 4.5, 5.5], [True, True, True, False])  # +0.5 N on every scenario, one door lost
    delta = paired_differences(entry, reference, resamples=200)
    assert delta["dAHF"] == pytest.approx(0.5)
    assert delta["dAHF_ci"] == pytest.approx([0.5, 0.5]), "every paired resample moves by the same 0.5 N"
    assert delta["dSuR"] == pytest.approx(-25.0)
    low, high = delta["dSuR_ci"]
    assert low <= -25.0 <= high and high <= 0.0
    assert not non_inferior(delta), "25 points lost"
    assert non_inferior({"dSuR": NON_INFERIORITY["SuR"], "dAHF": NON_INFERIORITY["AHF"]}), "the margin is inclusive"
    assert not non_inferior({"dSuR": 0.0, "dAHF": NON_INFERIORITY["AHF"] + 1e-3})


def test_a_paired_comparison_refuses_other_scenarios():
    with pytest.raises(ValueError, match="same scenarios"):
        paired_differences(traces([1.0, 2.0], [True, True]), traces([1.0], [True]))

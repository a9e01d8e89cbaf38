"""Same seed, same result, before and after any optimisation (issue #7)."""

from __future__ import annotations

import pandas as pd
from golden import FORCE_TOLERANCE_N, GOLDEN_PATH, deviations_beyond_tolerance, golden_traces


def test_traces_match_the_golden_reference():
    expected = pd.read_parquet(GOLDEN_PATH)
    actual = golden_traces()
    assert set(expected.columns) <= set(actual.columns), "a trace column was removed"
    # New columns (e.g. the measured force) are additions, not behavioural changes: compare the stored ones.
    off = deviations_beyond_tolerance(actual[expected.columns], expected)
    assert not off, f"traces moved beyond the tolerance (largest deviation per column): {off}"


def test_the_comparison_passes_solver_noise_and_flags_a_change_of_behaviour():
    expected = pd.read_parquet(GOLDEN_PATH)
    noisy = expected.assign(harmful_force=expected["harmful_force"] + 0.1 * FORCE_TOLERANCE_N)
    assert deviations_beyond_tolerance(noisy, expected) == {}
    changed = expected.copy()
    changed.loc[40, "effective_force"] += 0.5
    assert set(deviations_beyond_tolerance(changed, expected)) == {"effective_force"}
    late = expected.assign(t=expected["t"] + 1e-9)
    assert set(deviations_beyond_tolerance(late, expected)) == {"t"}

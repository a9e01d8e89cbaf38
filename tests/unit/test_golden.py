"""Same seed, same result, before and after any optimisation (issue #7)."""

from __future__ import annotations

import pandas as pd
from golden import GOLDEN_PATH, golden_traces


def test_traces_match_the_golden_reference():
    expected = pd.read_parquet(GOLDEN_PATH)
    actual = golden_traces()
    assert set(expected.columns) <= set(actual.columns), "a trace column was removed"
    # Re-ordered floating-point arithmetic (an optimisation) changes the last bits, which 2,000 steps of
    # dynamics amplify to ~1e-4 N; a behavioural change moves forces by newtons.
    # New columns (e.g. the measured force) are additions, not behavioural changes: compare the stored ones.
    pd.testing.assert_frame_equal(actual[expected.columns], expected, check_exact=False, rtol=0, atol=1e-3)

"""The paper's published numbers (SafeDiff, CoRL 2025), transcribed from its Table 1 and Table 2.

These are **the paper's** results, for side-by-side comparison only; nothing in safediff computes
them and no result of ours is ever taken from here. Method names use our keys
(:data:`safediff_core.methods.METHODS`).
"""

from __future__ import annotations

import pandas as pd

TABLE1_COLUMNS = ("method", "split", "SuR", "AHF", "MHF", "SaR95@5", "SaR80@5", "SaR95@10", "SaR80@10")
_TABLE1 = (
    ("shf", "test_seen", 69.50, 7.68, 19.05, 0.10, 0.66, 6.09, 43.12),
    ("haptic_act", "test_seen", 47.10, 8.41, 27.32, 0.00, 0.04, 3.12, 25.18),
    ("unidoormanip", "test_seen", 49.50, 9.78, 22.10, 0.00, 0.04, 0.53, 7.00),
    ("safediff_v", "test_seen", 78.89, 6.31, 16.86, 0.83, 7.87, 22.41, 57.65),
    ("safediff", "test_seen", 80.07, 5.07, 15.03, 6.10, 25.28, 49.25, 78.73),
    ("shf", "test_unseen", 68.09, 7.51, 18.80, 0.00, 0.66, 8.82, 47.55),
    ("haptic_act", "test_unseen", 43.94, 8.57, 27.34, 0.02, 0.49, 2.40, 23.05),
    ("unidoormanip", "test_unseen", 52.70, 9.47, 21.65, 0.00, 0.00, 0.75, 11.82),
    ("safediff_v", "test_unseen", 51.49, 13.08, 22.50, 0.87, 2.57, 8.15, 21.35),
    ("safediff", "test_unseen", 81.03, 5.08, 14.59, 5.13, 24.90, 55.54, 79.33),
)


def paper_table1() -> pd.DataFrame:
    """Table 1 of the paper (simulation; %, N), one row per (method, split), labelled ``source = paper``."""
    frame = pd.DataFrame(_TABLE1, columns=list(TABLE1_COLUMNS))
    frame.insert(0, "source", "paper")
    return frame

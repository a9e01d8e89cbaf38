"""The paper's published numbers (SafeDiff, CoRL 2025), transcribed from its Table 1 and Table 2.

These are **the paper's** results, for side-by-side comparison only; nothing in safediff computes
them and no result of ours is ever taken from here. Method names use our keys
(:data:`safediff_core.experiments.methods.METHODS`).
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


TABLE2_COLUMNS = (
    "method",
    "cell",
    "training",
    "SuR",
    "AHF",
    "MHF",
    "SaR95@10",
    "SaR80@10",
    "SaR95@15",
    "SaR80@15",
)
_TABLE2 = (
    ("shf", "seen", "Real 100%", 100, 9.038, 21.781, 0, 0, 100, 100),
    ("safediff", "seen", "Real 100%", 100, 4.737, 16.774, 60, 100, 100, 100),
    ("safediff", "seen", "Sim 100% + Real 20%", 100, 3.763, 18.581, 100, 100, 100, 100),
    ("shf", "unseen", "Real 100%", 100, 10.786, 23.880, 0, 0, 60, 90),
    ("safediff", "unseen", "Real 100%", 100, 6.564, 17.339, 10, 50, 50, 100),
    ("safediff", "unseen", "Sim 100% + Real 20%", 100, 4.709, 17.338, 10, 60, 60, 100),
    ("shf", "seen + disturbance", "Real 100%", 100, 18.803, 31.855, 0, 0, 0, 0),
    ("safediff", "seen + disturbance", "Real 100%", 100, 6.250, 28.143, 0, 100, 100, 100),
)


def paper_table2() -> pd.DataFrame:
    """Table 2 of the paper (a real KUKA iiwa14, 10 trials per cell; %, N), labelled ``source = paper``.

    ``cell`` is which doors and whether the disturbance was on; ``training`` the paper's training set.
    """
    frame = pd.DataFrame(_TABLE2, columns=list(TABLE2_COLUMNS))
    frame.insert(0, "source", "paper")
    return frame

"""The paper's published numbers (SafeDiff, CoRL 2025) as tables: its Table 1 and Table 2, assembled
from the method records (:data:`safediff_core.task.methods.METHODS`), where they are transcribed.

These are **the paper's** results, for side-by-side comparison only; nothing in safediff computes
them and no result of ours is ever taken from here.
"""

from __future__ import annotations

import pandas as pd

from safediff_core.task.methods import METHODS, TABLE1_SCORES, TABLE2_SCORES, MethodRecord

TABLE1_COLUMNS = ("method", "split", *TABLE1_SCORES)
TABLE2_COLUMNS = ("method", "cell", "training", *TABLE2_SCORES)


def _in_paper_order() -> list[MethodRecord]:
    return sorted((r for r in METHODS.values() if r.paper_position is not None), key=lambda r: r.paper_position)


def paper_table1() -> pd.DataFrame:
    """Table 1 of the paper (simulation; %, N), one row per (method, split), labelled ``source = paper``."""
    rows = [
        (record.name, split, *scores)
        for split in ("test_seen", "test_unseen")
        for record in _in_paper_order()
        if (scores := record.paper_table1.get(split)) is not None
    ]
    frame = pd.DataFrame(rows, columns=list(TABLE1_COLUMNS))
    frame.insert(0, "source", "paper")
    return frame


def paper_table2() -> pd.DataFrame:
    """Table 2 of the paper (a real KUKA iiwa14, 10 trials per cell; %, N), labelled ``source = paper``.

    ``cell`` is which doors and whether the disturbance was on; ``training`` the paper's training set.
    """
    cells = ("seen", "unseen", "seen + disturbance")
    rows = [
        (record.name, row.cell, row.training, *row.scores)
        for cell in cells
        for record in _in_paper_order()
        for row in record.paper_table2
        if row.cell == cell
    ]
    frame = pd.DataFrame(rows, columns=list(TABLE2_COLUMNS))
    frame.insert(0, "source", "paper")
    return frame

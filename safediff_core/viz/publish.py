"""Where a notebook's results leave it: every figure, table and text under the figures folder, written
atomically with a provenance file beside it (commit, profile, seed, wall time, machine).

A notebook makes one :class:`Publisher` from its parameters, so that each result names only what is
its own: the file, a figure's alt text, and the facts its provenance adds (a run's name, the trials
per cell). A fact may override the notebook's profile, seed or wall time, as for a figure drawn from
a committed study rather than from this run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from safediff_core.utils.atomic import atomic_path, write_text_atomic
from safediff_core.utils.provenance import Stopwatch, write_provenance
from safediff_core.viz.figures import save_figure


@dataclass
class Publisher:
    """Writes one notebook's results to ``folder``; each provenance file shares its result's stem."""

    folder: Path
    profile: str
    seed: int
    produced_by: str
    """The notebook, as the provenance names it (``notebooks/02_safediff.ipynb``)."""
    clock: Stopwatch = field(default_factory=Stopwatch)
    """The notebook's stopwatch: a result's wall time is the time since the notebook started."""

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)

    def figure(self, fig: plt.Figure, name: str, *, alt: str, **facts) -> Path:
        """Save ``fig`` as ``name`` (PNG, tight bounding box) with ``alt``, what it shows in words for a
        reader who cannot see it (kept in the PNG and its provenance; the course site uses it)."""
        if not alt or not alt.strip():
            raise ValueError(f"{name}: a figure needs its alt text, what it shows in words")
        return save_figure(fig, self.folder / name, alt=alt.strip(), **self._facts(facts))

    def table(
        self, frame: pd.DataFrame, name: str, *, index: bool = False, markdown: str | None = None, **facts
    ) -> Path:
        """Write ``frame`` as the CSV ``name``; ``markdown``: the same table as a reader sees it, written
        beside it with the ``.md`` suffix under the same provenance."""
        path = self._target(name)
        with atomic_path(path) as tmp:
            frame.to_csv(tmp, index=index)
        if markdown is not None:
            write_text_atomic(path.with_suffix(".md"), markdown)
        self._provenance(path, facts)
        return path

    def text(self, text: str, name: str, **facts) -> Path:
        """Write ``text`` (markdown, a reading of the results) as ``name``."""
        path = self._target(name)
        write_text_atomic(path, text)
        self._provenance(path, facts)
        return path

    def record(self, name: str, **facts) -> Path:
        """The provenance of ``name``, a file other code wrote into the folder (a 3-D scene)."""
        path = self.folder / name
        if not path.exists():
            raise FileNotFoundError(f"{path}: write the file before recording where it came from")
        return self._provenance(path, facts)

    def _target(self, name: str) -> Path:
        self.folder.mkdir(parents=True, exist_ok=True)
        return self.folder / name

    def _facts(self, facts: dict) -> dict:
        base = {"profile": self.profile, "seed": self.seed, "wall_time_s": self.clock.elapsed}
        return {**base, "produced_by": self.produced_by, **facts}

    def _provenance(self, path: Path, facts: dict) -> Path:
        return write_provenance(path.with_suffix(".json"), **self._facts({"figure": path.name, **facts}))

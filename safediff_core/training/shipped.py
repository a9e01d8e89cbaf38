"""Where the shipped models live: the ``quick`` models that ``make reproduce`` trained, kept in the
repository with int8 weights, so a notebook plans with a trained SafeDiff at once instead of
training it first (the notebooks' fast path, ``use_pretrained = True``).

``pretrained/<profile>/<name>/`` mirrors a training run folder, so everything that reads a run
reads a shipped model too. ``name`` is the method for the main-simulator planners (``safediff``,
``haptic_act``, ...) and the Table 2 recipe for the real-proxy trainings (``safediff_real``, ...):

* ``best/``: the checkpoint (``models.checkpoint``), its weight matrices stored as int8 with one
  scale per row (``models.weight_encoding``);
* ``train_log.csv``: the run's training curves (the notebooks plot them);
* ``provenance.json``: commit, profile, seed, machine and the run folder it was exported from;
* ``check.json``: what the shipped weights do on a few ``test_unseen`` scenarios, measured at export
  (``experiments.pretrained`` writes, and re-measures, it; the tests do so for every shipped model).

int8 quarters the files (a paper-size SafeDiff is 6.7 M parameters: 6.7 MB instead of 27).
Loading decodes the weights into the float32 model, so a shipped model plans like the run it came
from but not bit-identically: its own closed-loop numbers are those of ``check.json``, and the
committed figures come from the float32 runs of ``make reproduce``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from safediff_core.errors import SafeDiffError

PRETRAINED_DIR = Path(__file__).resolve().parents[2] / "pretrained"
"""``pretrained/`` at the repository root."""

SHIPPED_PROFILES = ("quick",)
"""Profiles whose models are shipped: ``smoke`` models mean nothing, ``full`` ones are too slow to make."""
SHIPPED_ENCODING = "int8"
"""How the shipped checkpoints store their weights (``models.weight_encoding``)."""


class PretrainedError(SafeDiffError):
    """A shipped model that is missing, incomplete or does not do what it recorded."""


@dataclass(frozen=True)
class ShippedModel:
    """Where one shipped model lives."""

    profile: str
    name: str
    """The method, or the Table 2 recipe of a real-proxy training."""
    root: Path = PRETRAINED_DIR

    @property
    def folder(self) -> Path:
        return Path(self.root) / self.profile / self.name

    @property
    def checkpoint(self) -> Path:
        return self.folder / "best"

    def provenance(self) -> dict:
        path = self.folder / "provenance.json"
        if not path.exists():
            raise PretrainedError(f"{path} is missing: {self.folder} is not a complete shipped model")
        return json.loads(path.read_text())

    def available(self, seed: int) -> bool:
        """Shipped, complete, and trained with training seed ``seed``."""
        complete = all((self.folder / name).exists() for name in ("best/config.json", "provenance.json", "check.json"))
        return complete and self.provenance().get("seed") == seed


def source_run_name(run_dir: Path) -> str:
    """The name of the training run a folder holds: its own for a run folder, the run it was exported
    from for a shipped model (so a check written against run names holds on both paths)."""
    path = Path(run_dir) / "provenance.json"
    source = json.loads(path.read_text()).get("source_run") if path.exists() else None
    return source or Path(run_dir).name


def shipped_run(profile: str, name: str, seed: int = 0, root: Path = PRETRAINED_DIR) -> Path | None:
    """The shipped model's folder (a run folder) for ``profile``, ``name`` (a method or a Table 2
    recipe) and training ``seed``, or None where none is shipped."""
    model = ShippedModel(profile, name, root)
    return model.folder if model.available(seed) else None

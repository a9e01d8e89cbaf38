"""Every method by name: one data-only record per method, which the rest of the package reads.

A record says what a method *is* to a reader and to the tables: its labels, whether it learns, the size
its network shrinks to at ``smoke``, its colour in every figure and the paper's published rows for it.
What *builds* it lives with the code that builds it, registered under the same name: the network in
``models.registry`` (learned methods), the planner in ``evaluation.planners`` (the non-learned
references; every learned method plans through its checkpoint). Adding a method is one record here
plus its code.

Light to import (no PyBullet, no torch), so the command line can check its arguments and answer in
one line before the simulator loads.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from safediff_core.errors import ConfigError

TABLE1_SCORES = ("SuR", "AHF", "MHF", "SaR95@5", "SaR80@5", "SaR95@10", "SaR80@10")
"""The columns of the paper's Table 1 (simulation; rates in %, forces in N)."""
TABLE2_SCORES = ("SuR", "AHF", "MHF", "SaR95@10", "SaR80@10", "SaR95@15", "SaR80@15")
"""The columns of the paper's Table 2 (a real KUKA iiwa14, 10 trials per cell)."""


@dataclass(frozen=True)
class PaperRow2:
    """One row of the paper's Table 2: which doors (``cell``), which training set, and its scores."""

    cell: str
    training: str
    scores: tuple[float, ...]
    """In the order of :data:`TABLE2_SCORES`."""


@dataclass(frozen=True)
class MethodRecord:
    """What describes one method; nothing here builds it."""

    name: str
    label: str
    """Name in tables and legends."""
    short_label: str
    """Name on axis ticks."""
    learned: bool
    """Plans from a trained checkpoint (``--checkpoint``); its network is ``models.registry``'s entry."""
    colour: str
    """Its colour in every figure (hex): the references greys and brown, the learned methods saturated."""
    reads_force: bool = False
    """Its network takes the force history (learned methods only): a force ablation
    (``policies.force_ablation``) can replace that history, and the studies' force-ablated twins are
    built for it. A method that never reads force has nothing to ablate."""
    privileged: bool = False
    """It plans from what no robot measures (the true arc, the push the simulator applies): a ceiling,
    not a competitor, and marked so in every table."""
    distils: bool = False
    """Below the ``paper`` profile it plans with a one-pass student distilled from the network it trains
    (``training.recipes.distils``); learned diffusion methods only."""
    smoke_network: Mapping[str, Any] = field(default_factory=dict)
    """Network fields the ``smoke`` profile overrides (the same layers at a few thousand parameters);
    learned methods only."""
    paper_table1: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    """The paper's Table 1 rows, split -> scores in the order of :data:`TABLE1_SCORES`."""
    paper_table2: tuple[PaperRow2, ...] = ()
    """The paper's Table 2 rows."""
    paper_position: int | None = None
    """Where the method's rows stand in the paper's tables (0 first), so ours print in its order."""

    def __post_init__(self) -> None:
        if self.privileged and self.learned:
            raise ConfigError(f"method {self.name!r}: a learned method plans from its observation alone")
        if (self.smoke_network or self.reads_force or self.distils) and not self.learned:
            raise ConfigError(f"method {self.name!r}: only a learned method has a network (smoke, force, student)")
        for split, scores in self.paper_table1.items():
            if len(scores) != len(TABLE1_SCORES):
                raise ConfigError(f"method {self.name!r}: paper Table 1 row {split!r} needs {len(TABLE1_SCORES)}")
        for row in self.paper_table2:
            if len(row.scores) != len(TABLE2_SCORES):
                raise ConfigError(f"method {self.name!r}: paper Table 2 row {row.cell!r} needs {len(TABLE2_SCORES)}")


_SMOKE_IMAGE = {"image_channels": (8, 8, 8, 8), "image_embed_dim": 16}
_SMOKE_UNET = {**_SMOKE_IMAGE, "dims": (8, 16), "step_embed_dim": 16}
_SMOKE_TRANSFORMER = {**_SMOKE_IMAGE, "model_dim": 16, "heads": 2}

_RECORDS = (
    MethodRecord("oracle", "oracle (true arc)", "oracle", False, "#333333", privileged=True),
    MethodRecord("geometric", "geometric (3 cm hinge error)", "geometric", False, "#9a9a9a"),
    MethodRecord("admittance", "admittance (adaptive, 3 cm start)", "admittance", False, "#8c564b"),
    MethodRecord("proprio", "proprioceptive rule (state only)", "proprio rule", False, "#c7a27c"),
    MethodRecord(
        "safediff",
        "SafeDiff (V+T)",
        "SafeDiff V+T",
        True,
        "#1f77b4",
        reads_force=True,
        distils=True,
        smoke_network={**_SMOKE_UNET, "force_token_dim": 16},
        paper_position=4,
        paper_table1={
            "test_seen": (80.07, 5.07, 15.03, 6.10, 25.28, 49.25, 78.73),
            "test_unseen": (81.03, 5.08, 14.59, 5.13, 24.90, 55.54, 79.33),
        },
        paper_table2=(
            PaperRow2("seen", "Real 100%", (100, 4.737, 16.774, 60, 100, 100, 100)),
            PaperRow2("seen", "Sim 100% + Real 20%", (100, 3.763, 18.581, 100, 100, 100, 100)),
            PaperRow2("unseen", "Real 100%", (100, 6.564, 17.339, 10, 50, 50, 100)),
            PaperRow2("unseen", "Sim 100% + Real 20%", (100, 4.709, 17.338, 10, 60, 60, 100)),
            PaperRow2("seen + disturbance", "Real 100%", (100, 6.250, 28.143, 0, 100, 100, 100)),
        ),
    ),
    MethodRecord(
        "safediff_v",
        "SafeDiff (V)",
        "SafeDiff V",
        True,
        "#e377c2",
        distils=True,
        smoke_network={**_SMOKE_UNET, "force_token_dim": 16},
        paper_position=3,
        paper_table1={
            "test_seen": (78.89, 6.31, 16.86, 0.83, 7.87, 22.41, 57.65),
            "test_unseen": (51.49, 13.08, 22.50, 0.87, 2.57, 8.15, 21.35),
        },
    ),
    MethodRecord(
        "shf",
        "See-Hear-Feel (Li et al. 2022)",
        "SHF",
        True,
        "#2ca02c",
        reads_force=True,
        smoke_network={**_SMOKE_TRANSFORMER, "layers": 1},
        paper_position=0,
        paper_table1={
            "test_seen": (69.50, 7.68, 19.05, 0.10, 0.66, 6.09, 43.12),
            "test_unseen": (68.09, 7.51, 18.80, 0.00, 0.66, 8.82, 47.55),
        },
        paper_table2=(
            PaperRow2("seen", "Real 100%", (100, 9.038, 21.781, 0, 0, 100, 100)),
            PaperRow2("unseen", "Real 100%", (100, 10.786, 23.880, 0, 0, 60, 90)),
            PaperRow2("seen + disturbance", "Real 100%", (100, 18.803, 31.855, 0, 0, 0, 0)),
        ),
    ),
    MethodRecord(
        "unidoormanip",
        "UniDoorManip",
        "UniDoorManip",
        True,
        "#9467bd",
        smoke_network=_SMOKE_UNET,
        paper_position=2,
        paper_table1={
            "test_seen": (49.50, 9.78, 22.10, 0.00, 0.04, 0.53, 7.00),
            "test_unseen": (52.70, 9.47, 21.65, 0.00, 0.00, 0.75, 11.82),
        },
    ),
    MethodRecord(
        "haptic_act",
        "Haptic-ACT",
        "Haptic-ACT",
        True,
        "#ff7f0e",
        reads_force=True,
        smoke_network={
            **_SMOKE_TRANSFORMER,
            "encoder_layers": 1,
            "decoder_layers": 1,
            "cvae_layers": 1,
            "latent_dim": 8,
        },
        paper_position=1,
        paper_table1={
            "test_seen": (47.10, 8.41, 27.32, 0.00, 0.04, 3.12, 25.18),
            "test_unseen": (43.94, 8.57, 27.34, 0.02, 0.49, 2.40, 23.05),
        },
    ),
)

METHODS: dict[str, MethodRecord] = {record.name: record for record in _RECORDS}
"""Every method: the non-learned references (the privileged oracle, the noisy-hinge geometric planner,
the adaptive admittance planner on the same noisy hinge, the proprioceptive rule that reads the robot
state alone), then the learned methods. The paper's
numbers in the records are **the paper's** (transcribed from its Tables 1 and 2), for side-by-side
comparison only; no result of ours is ever taken from them. Add one with :func:`register_method`."""


def register_method(record: MethodRecord) -> MethodRecord:
    """Add a method to :data:`METHODS` (refused if its name is taken); returns the record."""
    if record.name in METHODS:
        raise ConfigError(f"method {record.name!r} is already registered")
    METHODS[record.name] = record
    return record


VARIANTS = {"+dagger": ("+ DAgger", "+ DAgger")}
"""Suffixes of derived result keys (a method trained further), with their long and short label suffix."""


def reference_methods() -> tuple[str, ...]:
    """The non-learned planners, registered ones included (every call reads :data:`METHODS` anew)."""
    return tuple(name for name, m in METHODS.items() if not m.learned)


def learned_methods() -> tuple[str, ...]:
    """The methods that plan from a trained checkpoint, registered ones included."""
    return tuple(name for name, m in METHODS.items() if m.learned)


def force_reading_methods() -> tuple[str, ...]:
    """The learned methods whose network reads the force history (:attr:`MethodRecord.reads_force`)."""
    return tuple(name for name, m in METHODS.items() if m.reads_force)


def get_method(name: str) -> MethodRecord:
    """Method lookup with an error that lists the valid names."""
    if name not in METHODS:
        raise ConfigError(f"unknown method {name!r}: choose one of {', '.join(METHODS)}")
    return METHODS[name]


TRAINING_SUFFIXES = ("_real", "_sim_real20", "_sim")
"""Suffixes of the keys of a method trained on another set (Table 2's recipes, ``training.real_proxy.RECIPES``:
real-proxy demonstrations, simulation plus a fifth of them, simulation alone)."""


def base_method(key: str) -> str | None:
    """The method a result key belongs to: itself, or the method it names with one of :data:`VARIANTS`'
    or :data:`TRAINING_SUFFIXES`' suffixes (``safediff_v+dagger`` -> ``safediff_v``,
    ``haptic_act_sim_real20`` -> ``haptic_act``); ``None`` for any other key."""
    if key in METHODS:
        return key
    for suffix in (*VARIANTS, *TRAINING_SUFFIXES):
        if key.endswith(suffix) and key[: -len(suffix)] in METHODS:
            return key[: -len(suffix)]
    return None


def method_label(key: str, short: bool = False) -> str:
    """The label of a method or a derived key (``safediff+dagger``); unknown keys label themselves."""
    for suffix, labels in VARIANTS.items():
        if key.endswith(suffix) and key[: -len(suffix)] in METHODS:
            return f"{method_label(key[: -len(suffix)], short)} {labels[short]}"
    if key not in METHODS:
        return key
    return METHODS[key].short_label if short else METHODS[key].label


def result_keys() -> tuple[str, ...]:
    """Every key a result table may carry: the methods and their derived variants."""
    return tuple(METHODS) + tuple(f"{m}{s}" for s in VARIANTS for m in learned_methods())


class _Labels(Mapping[str, str]):
    """Every result key's label, read from the records at each lookup (so a method registered after
    import is labelled like the others)."""

    def __init__(self, short: bool) -> None:
        self._short = short

    def __getitem__(self, key: str) -> str:
        if key not in result_keys():
            raise KeyError(key)
        return method_label(key, self._short)

    def __iter__(self) -> Iterator[str]:
        return iter(result_keys())

    def __len__(self) -> int:
        return len(result_keys())


METHOD_LABELS: Mapping[str, str] = _Labels(short=False)
"""Label of every result key, for tables and legends."""
SHORT_LABELS: Mapping[str, str] = _Labels(short=True)
"""Short label of every result key, for axis ticks."""

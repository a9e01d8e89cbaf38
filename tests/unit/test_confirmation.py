"""A confirmation is declared before it runs: a test split, a base seed no row of the study has used,
and every cell it then runs must match the declaration, or it is refused naming the difference."""

from __future__ import annotations

import json

import pytest

from safediff_core.errors import ConfigError
from safediff_core.studies.force_reactive import Confirmation


def _confirmation(**changes) -> Confirmation:
    fields = dict(
        split="test_unseen", scenario_seed=7, episodes=150, train_seeds=(0, 1, 2), labels=("reactive", "oracle"),
        selection="lean", epochs=8,
    )  # fmt: skip
    return Confirmation(**(fields | changes))


def test_a_declaration_is_written_once_read_back_and_never_replaced(tmp_path):
    path = tmp_path / "confirmation.json"
    record = _confirmation().declare(path, results=[{"split": "val", "scenario_seed": 7}])
    assert record["scenario_seed"] == 7 and len(record["commit"]) >= 7 and "declared_utc" in record
    assert Confirmation.read(path) == _confirmation()
    assert _confirmation().declare(path, results=[]) == json.loads(path.read_text()), "declaring again is a no-op"
    with pytest.raises(ConfigError, match="declares another confirmation"):
        _confirmation(scenario_seed=8).declare(path, results=[])
    assert Confirmation.read(path) == _confirmation(), "the declaration stands as written"


def test_a_seen_base_seed_or_val_cannot_be_declared_and_a_missing_declaration_is_named(tmp_path):
    with pytest.raises(ConfigError, match="base seed 0 of test_unseen has been used"):
        _confirmation(scenario_seed=0).declare(tmp_path / "c.json", [{"split": "test_unseen", "scenario_seed": 0}])
    with pytest.raises(ConfigError, match="`val` is where choices are made"):
        _confirmation(split="val")
    with pytest.raises(ConfigError, match="no confirmation is declared"):
        Confirmation.read(tmp_path / "missing.json")
    assert not (tmp_path / "c.json").exists()


def test_every_cell_must_match_the_declaration():
    declared = _confirmation()
    cell = dict(split="test_unseen", scenario_seed=7, episodes=150, selection="lean", epochs=8, labels="oracle")
    declared.check(**cell, train_seed=2, methods=("safediff_v", "safediff"))
    for change, message in (
        ({"scenario_seed": 0}, "scenario_seed 7, not 0"),
        ({"episodes": 40}, "episodes 150, not 40"),
        ({"epochs": None}, "epochs 8, not None"),
        ({"labels": "push_compensated"}, "labels are"),
    ):
        with pytest.raises(ConfigError, match=message):
            declared.check(**(cell | change), train_seed=0, methods=("safediff",))
    with pytest.raises(ConfigError, match="training seeds are"):
        declared.check(**cell, train_seed=3, methods=("safediff",))
    with pytest.raises(ConfigError, match="methods are"):
        declared.check(**cell, train_seed=0, methods=("see_hear_feel",))

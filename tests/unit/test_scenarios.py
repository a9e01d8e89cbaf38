"""Scenario sets are the same for every method and every request size."""

from __future__ import annotations

import pytest

from safediff_core.sim.doors import SEEN_DOOR_IDS, UNSEEN_DOOR_IDS
from safediff_core.task.scenarios import scenario_set


def test_prefix_stable_and_deterministic():
    assert scenario_set("test_unseen", 5) == scenario_set("test_unseen", 20)[:5]
    assert scenario_set("test_seen", 3, base_seed=1) != scenario_set("test_seen", 3, base_seed=0)


def test_splits_use_their_doors_and_never_share_seeds():
    unseen = scenario_set("test_unseen", 24)
    assert {s.door_id for s in unseen} == set(UNSEEN_DOOR_IDS)
    assert {s.door_id for s in scenario_set("train", 200)} <= set(SEEN_DOOR_IDS)
    seeds = {s.seed for s in unseen} | {s.seed for s in scenario_set("test_seen", 24)}
    assert len(seeds) == 48


@pytest.mark.parametrize("split, n, message", [("validation", 3, "unknown split"), ("test_seen", 0, "> 0")])
def test_bad_requests(split, n, message):
    with pytest.raises(ValueError, match=message):
        scenario_set(split, n)

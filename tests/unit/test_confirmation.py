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


def _lean(method, seed, sur, ahf, ablation=None):
    return {
        "split": "test_unseen", "scenario_seed": 7, "labels": "reactive", "selection": "lean", "epochs": 8,
        "condition": "lean", "method": method, "force_ablation": ablation, "train_seed": seed, "SuR": sur, "AHF": ahf,
    }  # fmt: skip


def _probe(seed, constant, held):
    return {
        "method": "safediff", "split": "test_unseen", "scenario_seed": 7, "epochs": 8, "labels": "reactive",
        "selection": "lean", "train_seed": seed, "radial": {"median_mm_per_n": constant},
        "radial_lean_held": {"median_mm_per_n": held},
    }  # fmt: skip


def test_the_verdicts_read_each_target_off_the_rows_and_stay_open_until_every_seed_ran():
    from safediff_core.studies.force_reactive import confirmation_verdicts

    declared = _confirmation(train_seeds=(0, 1))
    rows = [_lean("safediff", 0, 75.0, 6.4), _lean("safediff_v", 0, 6.0, 8.4), _lean("safediff", 0, 9.0, 8.9, "mean")]
    probes = [_probe(0, -0.20, -0.19)]
    first = [v["holds"] for v in confirmation_verdicts(rows, probes, declared, -0.24)]
    assert first == [None, None, None, None], "one seed of two: a bar met so far is still open"
    failing = confirmation_verdicts([*rows[:2], _lean("safediff", 0, 30.0, 8.9, "mean")], probes, declared, -0.24)
    assert [v["holds"] for v in failing] == [None, None, False, None], "a bar failed by one seed fails already"
    rows += [
        _lean("safediff", 1, 40.0, 7.0),
        _lean("safediff_v", 1, 10.0, 8.0),
        _lean("safediff", 1, 30.0, 8.0, "mean"),
    ]
    probes += [_probe(1, -0.11, -0.13)]
    verdicts = confirmation_verdicts(rows, probes, declared, -0.24)
    assert [v["holds"] for v in verdicts] == [False, True, False, False]
    assert "seed 1: 40.0 %" in verdicts[0]["evidence"] and "(-0.120)" in verdicts[3]["claim"]
    calm = {"split": "test_unseen", "scenario_seed": 7, "labels": "reactive", "selection": "lean", "epochs": 8,
            "method": "safediff", "condition": "calm", "dAHF_ci": [0.0, 0.4]}  # fmt: skip
    paired = [calm | {"train_seed": 0, "dSuR": -2.0, "dAHF": 0.2}]
    assert confirmation_verdicts(rows, probes, declared, -0.24, paired=paired)[-1]["holds"] is None, "seed 1 unpaired"
    paired.append(calm | {"train_seed": 1, "dSuR": 0.0, "dAHF": 0.35})
    last = confirmation_verdicts(rows, probes, declared, -0.24, paired=paired)[-1]
    assert last["holds"] is False and "seed 1: +0.0 points, +0.35 N" in last["evidence"], "0.35 N is past the 0.3 N bar"


def test_the_lean_tick_forces_split_each_push_into_its_first_tick_and_the_rest(tmp_path):
    import pandas as pd

    from safediff_core.studies.force_reactive import eval_folder_name, lean_tick_forces

    row = _lean("safediff", 0, 75.0, 6.4) | {"episodes": 1}
    calm = row | {"condition": "calm"}
    folder = tmp_path / "eval" / eval_folder_name(row)
    folder.mkdir(parents=True)
    trace = pd.DataFrame(
        {
            "harmful_force": [1.0, 20.0, 6.0, 4.0, 3.0],
            "disturbed": [False, True, True, True, False],
            "peak_exempt": [False, True, False, False, False],
        }
    )
    trace.to_parquet(folder / "traces.parquet")
    out = lean_tick_forces(tmp_path / "ticks.json", [row, calm], tmp_path / "eval")
    assert len(out) == 1, "calm rows have no lean ticks"
    assert (out[0]["AHF_lean_first_tick"], out[0]["AHF_lean_answerable"], out[0]["AHF_calm_states"]) == (20.0, 5.0, 2.0)
    assert out[0]["lean_states"] == 3 and lean_tick_forces(tmp_path / "ticks.json", [row], tmp_path / "eval") == out


def test_the_lean_size_reading_keeps_the_default_only_where_it_poses_the_question():
    from safediff_core.studies.lean_size import lean_size_markdown

    def row(method, size, sur, sur_a):
        return {"method": method, "lean_n": size, "split": "val", "scenario_seed": 0, "SuR": sur, "SuR_a": sur_a,
                "AHF": 5.0}  # fmt: skip

    posed = lean_size_markdown([row("oracle", 25.0, 25, 22), row("admittance", 25.0, 100, 38)])
    assert "leads by 75 points under (b), 16 under (a): the default **poses the question** and stays." in posed
    flat = lean_size_markdown([row("oracle", 25.0, 90, 90), row("admittance", 25.0, 100, 100)])
    assert "**does not pose the question**" in flat and "| val (0) | 25 |" in flat


def test_the_first_question_summary_gives_v_minus_v_t_per_condition_over_the_seeds():
    from safediff_core.studies.force_reactive import first_question_summary

    declared = _confirmation()
    rows = [
        _lean(method, seed, 90.0 + 5 * (method == "safediff"), ahf + seed) | {"condition": "execute8"}
        for seed in (0, 1)
        for method, ahf in (("safediff", 3.0), ("safediff_v", 4.5))
    ]
    table = first_question_summary(rows, declared).set_index("method")
    assert table.loc["safediff", "seeds"] == 2 and table.loc["safediff", "AHF"] == 3.5
    assert (
        table.loc["safediff", "AHF: V minus V+T (N)"] == 1.5 and table.loc["safediff", "SuR: V+T minus V (points)"] == 5
    )
    assert first_question_summary([], declared).empty


def test_the_two_labels_are_paired_scenario_by_scenario_and_only_where_both_sides_ran(tmp_path):
    import pandas as pd

    from safediff_core.studies.force_reactive import eval_folder_name, paired_labels

    def save(row, angles, harmful):
        folder = tmp_path / "eval" / eval_folder_name(row)
        folder.mkdir(parents=True)
        trace = {"episode": [0, 0, 1, 1], "door_angle_deg": angles, "harmful_force": harmful}
        pd.DataFrame(trace).to_parquet(folder / "traces.parquet")

    reactive = _lean("safediff", 0, 50.0, 1.0) | {"condition": "calm", "episodes": 2}
    oracle = reactive | {"labels": "oracle", "SuR": 100.0, "AHF": 2.0}
    twin = reactive | {"force_ablation": "mean"}
    alone = reactive | {"train_seed": 1}
    save(reactive, [10.0, 45.0, 5.0, 10.0], [1.0, 1.0, 1.0, 1.0])  # the second scenario never opens
    save(oracle, [10.0, 45.0, 10.0, 40.0], [2.0, 2.0, 2.0, 2.0])
    save(twin, [10.0, 45.0, 10.0, 40.0], [0.5, 0.5, 0.5, 0.5])
    out = paired_labels(tmp_path / "paired.json", [reactive, oracle, twin, alone], tmp_path / "eval")
    assert len(out) == 1, "a twin is not paired, nor a model whose other side never ran"
    assert out[0]["dSuR"] == pytest.approx(-50.0) and out[0]["dAHF"] == pytest.approx(-1.0)
    assert out[0]["dAHF_ci"] == pytest.approx([-1.0, -1.0]), "the same resamples on both sides: no spread here"
    assert (out[0]["SuR_reactive"], out[0]["SuR_oracle"]) == (50.0, 100.0)
    assert paired_labels(tmp_path / "paired.json", [reactive, oracle], tmp_path / "eval") == out, "logged once"

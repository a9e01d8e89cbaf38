"""Fingerprints keep their names: version 1 of ``utils.fingerprint`` gives every dataset, run and stored
evaluation the name it had before the regime had one value (``tests/data/fingerprints_v1.json``, written
by the code before that step), the shipped models included; a field added at its default changes none.

The pinned names are of the first frames (``sim.robot_model.FRAMES_VERSION`` 1, the robot's full
meshes): with it they are reproduced exactly, so nothing but the images renamed anything; at today's
frames every dataset and learned evaluation is another, every reference evaluation the same."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from safediff_core.data.generate import GenerateConfig, default_dataset_dir
from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.paths import project_root
from safediff_core.shipping import source_run_name
from safediff_core.sim import robot_model
from safediff_core.sim.disturbance import DEFAULT_KIND
from safediff_core.task.regime import Regime
from safediff_core.training import TrainingData
from safediff_core.training.runs import run_dir_for, teacher_run_dir_for
from safediff_core.utils.fingerprint import added_field, fingerprint_dict, stable_repr


@pytest.fixture
def first_frames(monkeypatch):
    """The images the pinned names were made of."""
    monkeypatch.setattr(robot_model, "FRAMES_VERSION", 1)


PINS = json.loads((Path(__file__).parents[1] / "data" / "fingerprints_v1.json").read_text())
REGIME_NAMES = ("disturbance_size", "arm_stiffness", "grasp_shift_m", "execute", "shifts")


def _regime(fields: dict, kind: str | None) -> tuple[Regime, dict]:
    """The regime a pinned case's flat fields name, and the fields left."""
    rest = {k: v for k, v in fields.items() if k not in REGIME_NAMES}
    return Regime(disturbance=kind, **{k: v for k, v in fields.items() if k in REGIME_NAMES}), rest


@pytest.mark.parametrize("case", sorted(PINS["generate"]))
def test_a_dataset_keeps_its_fingerprint(case, first_frames):
    pin = PINS["generate"][case]
    fields = dict(pin["fields"])
    regime, rest = _regime(fields, fields.pop("disturbance_kind", None))
    rest.pop("disturbance_kind", None)
    config = GenerateConfig(out=Path("/nonexistent"), regime=regime, **rest)
    assert config.fingerprint() == pin["fingerprint"]


@pytest.mark.parametrize("case", sorted(PINS["dataset_dir"]))
def test_the_notebooks_dataset_folders_keep_their_names(case, first_frames):
    profile, split = case.split("-", 1)
    assert default_dataset_dir(Path("/a"), profile, 0, split).name == PINS["dataset_dir"][case]


@pytest.mark.parametrize("case", sorted(PINS["eval_record"]))
def test_a_stored_evaluation_is_found_by_the_same_record(case, first_frames):
    pin = PINS["eval_record"][case]
    fields = dict(pin["fields"])
    disturbed, kind = fields.pop("disturbance", False), fields.pop("disturbance_kind", None)
    regime, rest = _regime(fields, (kind or DEFAULT_KIND) if disturbed else None)
    assert EvalConfig(regime=regime, **rest).record() == pin["record"]
    assert EvalConfig.from_record(pin["record"]).record() == pin["record"], "a stored record runs again exactly"


def _rollout_regime(overrides: dict) -> dict:
    overrides = dict(overrides)
    regime = Regime(
        disturbance=overrides.pop("rollout_disturbance", None),
        execute=overrides.pop("rollout_execute", 1),
        arm_stiffness=overrides.pop("rollout_arm_stiffness", None),
    )
    return {**overrides, "rollout_regime": regime}


@pytest.mark.parametrize("case", sorted(PINS["run_dir"]))
def test_a_run_folder_keeps_its_name(case, first_frames):
    pin = PINS["run_dir"][case]
    split = pin.get("split", "train")
    data = TrainingData(default_dataset_dir(Path("/a"), "quick", 0, split), split=split)
    overrides = _rollout_regime(pin["overrides"])
    assert run_dir_for(Path("/a"), "quick", pin["method"], data, 0, **overrides).name == pin["run"]
    assert teacher_run_dir_for(Path("/a"), "quick", pin["method"], data, 0, **overrides).name == pin["teacher"]


@pytest.mark.parametrize("method", ["safediff", "safediff_v", "shf", "unidoormanip", "haptic_act"])
def test_every_shipped_main_model_is_the_run_its_recipe_names(method, first_frames):
    shipped = project_root() / "pretrained" / "quick" / method
    data = default_dataset_dir(Path("/a"), "quick", 0)
    assert source_run_name(shipped) == run_dir_for(Path("/a"), "quick", method, data, 0).name


def test_todays_frames_rename_every_dataset_and_learned_evaluation_and_no_reference_one():
    for case, pin in PINS["generate"].items():
        fields = dict(pin["fields"])
        regime, rest = _regime(fields, fields.pop("disturbance_kind", None))
        assert GenerateConfig(out=Path("/nonexistent"), regime=regime, **rest).fingerprint() != pin["fingerprint"], case
    for case, pin in PINS["eval_record"].items():
        fields = dict(pin["fields"])
        disturbed, kind = fields.pop("disturbance", False), fields.pop("disturbance_kind", None)
        regime, rest = _regime(fields, (kind or DEFAULT_KIND) if disturbed else None)
        record = EvalConfig(regime=regime, **rest).record()
        learned = rest["method"] == "safediff"
        assert record == (pin["record"] | {"frames": robot_model.FRAMES_VERSION} if learned else pin["record"]), case
        if learned:
            with pytest.raises(ConfigError, match="frames version 1"):
                EvalConfig.from_record(pin["record"])


@dataclasses.dataclass(frozen=True)
class _Before:
    size: float = 1.0
    name: str = "a"


@dataclasses.dataclass(frozen=True)
class _After:
    size: float = 1.0
    name: str = "a"
    gain: float = added_field(0.5)


def test_a_field_added_at_its_default_leaves_the_digested_text_unchanged():
    assert stable_repr(_Before()) == repr(_Before())
    assert stable_repr((_After(), [1, 2], {"k": None})).replace("_After", "_Before") == repr(
        (_Before(), [1, 2], {"k": None})
    )
    assert fingerprint_dict(_After()) == dataclasses.asdict(_Before())
    assert "gain=0.7" in stable_repr(_After(gain=0.7))
    assert fingerprint_dict(_After(gain=0.7))["gain"] == 0.7

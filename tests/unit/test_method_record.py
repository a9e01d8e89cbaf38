"""A method is one record plus its code: a dummy learned method, added in one place, is found by the
command line, training, evaluation, the figures and the paper table."""

from __future__ import annotations

import json

import pytest

from safediff_core.models.normalizer import Normalizer
from safediff_core.models.registry import METHOD_SPECS, MethodSpec, build_model
from safediff_core.models.safediff import SafeDiffConfig
from safediff_core.task.methods import METHODS, MethodRecord, get_method, register_method

DUMMY = MethodRecord(
    "dummy",
    "Dummy (a test's method)",
    "Dummy",
    learned=True,
    colour="#123456",
    reads_force=True,
    distils=True,
    smoke_network={"image_channels": (8, 8, 8, 8), "image_embed_dim": 16, "dims": (8, 16), "step_embed_dim": 16},
    paper_table1={"test_unseen": (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)},
    paper_position=9,
)


@pytest.fixture
def dummy(monkeypatch):
    monkeypatch.setitem(METHODS, DUMMY.name, DUMMY)
    monkeypatch.setitem(METHOD_SPECS, DUMMY.name, MethodSpec(SafeDiffConfig, fixed={"tactile": True}))
    return DUMMY


def test_a_dummy_method_reaches_training_figures_and_the_paper_table(dummy):
    from safediff_core.studies.paper_tables import paper_table1
    from safediff_core.training.recipes import model_config_for_profile, train_config_for_profile
    from safediff_core.viz.style import method_colours

    config = model_config_for_profile("smoke", "dummy")
    assert config.dims == (8, 16) and config.tactile is True
    assert train_config_for_profile("smoke").epochs > 0
    assert method_colours(["oracle", "dummy"])["dummy"] == "#123456"
    row = paper_table1().query("method == 'dummy'")
    assert row[["split", "SuR", "SaR80@10"]].values.tolist() == [["test_unseen", 1.0, 7.0]]
    assert paper_table1()["method"].iloc[-1] == "dummy", "rows follow the records' paper positions"


def test_a_dummy_method_is_built_at_smoke_and_evaluated_through_the_command_line(dummy, tmp_path, capsys):
    from safediff_core.cli import main
    from safediff_core.models.checkpoint import save_checkpoint
    from safediff_core.training.recipes import model_config_for_profile

    with pytest.raises(SystemExit):
        main(["train", "--help"])
    assert "dummy" in capsys.readouterr().out, "train --help lists it among the learned methods"
    model = build_model("dummy", model_config_for_profile("smoke", "dummy"))
    save_checkpoint(
        tmp_path / "run" / "best", model, "dummy", Normalizer([0.0] * 27, [1.0] * 27, [0.0] * 7, [1.0] * 7, [10.0] * 3)
    )
    out = tmp_path / "eval"
    argv = ["evaluate", "--method", "dummy", "--split", "test_unseen", "--episodes", "1", "--profile", "smoke"]
    assert main([*argv, "--workers", "1", "--checkpoint", str(tmp_path / "run"), "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["method"] == "dummy"


def test_a_registered_method_is_in_every_list_its_record_puts_it_in(dummy):
    from safediff_core.evaluation.config import EvalConfig
    from safediff_core.studies.calibration import learned_variants
    from safediff_core.studies.seed_table import SeedTableConfig
    from safediff_core.task.methods import (
        METHOD_LABELS,
        SHORT_LABELS,
        force_reading_methods,
        learned_methods,
        reference_methods,
        result_keys,
    )
    from safediff_core.training.recipes import distils, planner_configs

    assert "dummy" in learned_methods() and "dummy" not in reference_methods()
    assert {"dummy", "dummy+dagger"} <= set(result_keys())
    assert METHOD_LABELS["dummy"] == DUMMY.label and SHORT_LABELS["dummy+dagger"] == "Dummy + DAgger"
    assert "dummy" in force_reading_methods() and "safediff_v" not in force_reading_methods()
    assert distils("quick", "dummy") and not distils("paper", "dummy")
    assert planner_configs("quick", "dummy")[1].sampler == "distilled", "it plans with its one-pass student"
    variants = {(v.method, v.force_ablation) for v in learned_variants({"dummy": "run"}, 0)}
    assert variants == {("dummy", None), ("dummy", "mean"), ("dummy", "other")}, "its force-ablated twins"
    assert EvalConfig("dummy", "test_unseen", 1, checkpoint="run", force_ablation="mean").force_ablation == "mean"
    assert "dummy" in SeedTableConfig().methods
    assert SeedTableConfig(ablated=("dummy",), force_ablations=("mean",)).units().count(("dummy", 0, "mean")) == 1


def test_a_method_that_reads_no_force_has_no_force_ablation():
    from safediff_core.errors import ConfigError
    from safediff_core.evaluation.config import EvalConfig
    from safediff_core.studies.seed_table import SeedTableConfig

    with pytest.raises(ConfigError, match="'safediff_v' reads none"):
        EvalConfig("safediff_v", "test_unseen", 1, checkpoint="run", force_ablation="mean")
    with pytest.raises(ConfigError, match="read no force history"):
        SeedTableConfig(ablated=("safediff_v",))


def test_a_name_is_registered_once():
    with pytest.raises(Exception, match="already registered"):
        register_method(get_method("safediff"))

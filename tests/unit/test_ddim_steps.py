"""DDIM step count as an evaluation setting, the parameterisation a checkpoint carries, and the step table."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.models.checkpoint import load_checkpoint, save_checkpoint, write_checksums
from safediff_core.models.diffusion import ConditionalDiffusion, DiffusionConfig
from safediff_core.models.latency import plan_latency_ms
from safediff_core.models.normalizer import Normalizer
from safediff_core.models.safediff import SafeDiffConfig
from safediff_core.policies.learned import LearnedPlanner
from safediff_core.studies.ddim_steps import ddim_markdown, ddim_record_markdown

TINY = {"dims": (8, 16), "image_size": 32, "image_embed_dim": 16, "step_embed_dim": 16, "force_token_dim": 16}


def tiny_checkpoint(path, prediction: str = "sample"):
    model = ConditionalDiffusion(SafeDiffConfig(**TINY), DiffusionConfig(prediction_type=prediction)).eval()
    save_checkpoint(path, model, "safediff", Normalizer([0.0] * 27, [1.0] * 27, [0.0] * 7, [1.0] * 7, [10.0] * 3))
    return path


def test_sample_steps_are_checked_and_recorded_only_when_set():
    with pytest.raises(ConfigError, match="sample_steps"):
        EvalConfig("safediff", "test_unseen", 2, checkpoint="x", sample_steps=0)
    with pytest.raises(ConfigError, match="sample_steps"):
        EvalConfig("oracle", "test_unseen", 2, sample_steps=4)
    assert "sample_steps" not in EvalConfig("safediff", "test_unseen", 2, checkpoint="x").record()
    assert EvalConfig("safediff", "test_unseen", 2, checkpoint="x", sample_steps=2).record()["sample_steps"] == 2


def test_the_record_stores_the_batch_that_ran():
    """A non-learned planner runs one environment at a time whatever ``batch`` says, so its stored
    config (the evaluation cache's key) is the same for every caller; a learned method runs its
    batch, or an even share of the episodes per worker where that is smaller."""
    assert EvalConfig("oracle", "test_unseen", 2, batch=20).record()["batch"] == 1
    assert EvalConfig("oracle", "test_unseen", 2).record() == EvalConfig("oracle", "test_unseen", 2, batch=20).record()
    learned = {"method": "safediff", "split": "test_unseen", "checkpoint": "x", "batch": 20}
    assert EvalConfig(episodes=40, workers=2, **learned).record()["batch"] == 20
    assert EvalConfig(episodes=150, workers=2, **learned).record()["batch"] == 20
    assert EvalConfig(episodes=10, workers=2, **learned).record()["batch"] == 5  # both workers busy
    assert EvalConfig(episodes=7, workers=2, **learned).record()["batch"] == 4
    assert EvalConfig(episodes=2, workers=1, **learned).record()["batch"] == 2


def test_a_checkpoint_keeps_its_parameterisation_and_older_ones_read_as_epsilon(tmp_path):
    run = tiny_checkpoint(tmp_path / "run", "sample")
    assert load_checkpoint(run)[0].diffusion_config.prediction_type == "sample"
    config = json.loads((run / "config.json").read_text())
    del config["diffusion_config"]["prediction_type"]  # as written before the setting existed
    (run / "config.json").write_text(json.dumps(config))
    write_checksums(run)  # sealed again: what an older checkpoint re-saved with checksums holds
    assert load_checkpoint(run)[0].diffusion_config.prediction_type == "epsilon"
    assert DiffusionConfig().prediction_type == "sample"
    with pytest.raises(ConfigError, match="prediction_type"):
        DiffusionConfig(prediction_type="velocity")


def test_the_planner_plans_with_the_step_count_asked_for(tmp_path):
    run = tiny_checkpoint(tmp_path / "run")
    assert LearnedPlanner.from_checkpoint(run, sample_steps=2).sample_steps == 2
    for traced in (False, True):
        latency = plan_latency_ms(run, steps=1, plans=2, traced=traced)
        assert math.isfinite(latency) and latency > 0


def test_the_step_table_prints_each_interval():
    row = {"ddim_steps": 2, "plan_ms_p50": 3.04, "failed_episodes": 0, "SuR": 87.5, "SuR_ci": [75.0, 97.5]}
    row |= {"AHF": 4.126, "AHF_ci": [3.0, 5.5], "MHF": 9.96, "MHF_ci": [8.0, 12.04]}
    older = ddim_markdown(pd.DataFrame([row]))
    assert "| 2 | 3.0 | - | 88 [75, 98] | 4.13 [3.00, 5.50] | 10.0 [8.0, 12.0] | 0 |" in older, "no traced column"
    traced = ddim_markdown(pd.DataFrame([row | {"plan_ms_p50_traced": 1.96}]))
    assert "| 2 | 3.0 | 2.0 | 88 [75, 98] |" in traced


def test_the_record_names_the_thread_count_it_was_timed_with():
    row = {"ddim_steps": 1, "plan_ms_p50": 16.6, "plan_ms_p50_traced": 9.8, "failed_episodes": 0}
    row |= {key: 1.0 for key in ("SuR", "AHF", "MHF")} | {f"{key}_ci": [0.5, 1.5] for key in ("SuR", "AHF", "MHF")}
    figures = {"checkpoint": "run", "method": "safediff", "split": "test_unseen", "episodes": 40, "seed": 0}
    record = {"figures": figures | {"rows": [row]}, "git_commit": "0" * 40, "wall_time_s": 1.0}
    record["machine"] = {"cpu_count": 2, "processor": "x86_64"}
    assert "batch 1, 2 threads," in ddim_record_markdown(record), "records before the field were timed with 2"
    record["figures"]["threads"] = 1
    assert "batch 1, 1 thread," in ddim_record_markdown(record)
    assert "| 1 | 16.6 | 9.8 |" in ddim_record_markdown(record)


def test_plans_are_timed_on_the_threads_asked_for_and_the_count_comes_back():
    import torch

    from safediff_core.utils.threads import torch_threads

    before = torch.get_num_threads()
    with pytest.raises(RuntimeError), torch_threads(1):
        assert torch.get_num_threads() == 1
        raise RuntimeError("a timing that fails")
    assert torch.get_num_threads() == before

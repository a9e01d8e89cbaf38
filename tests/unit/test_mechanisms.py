"""The visible mechanisms of notebooks 02-07 (the cells tagged ``mechanism``) compute what the package
computes, on the same input, at the level that can be equal: one training step's loss and gradients,
the same per-episode metrics and success readings, the same bootstrap interval for the same seed, the
same weights after one fine-tuning step, the same DAgger labels on the same episode. Each cell runs
alone here, as a student may change and rerun it."""

from __future__ import annotations

import copy
import json

import numpy as np
import pandas as pd
import pytest
import torch

from safediff_core.utils.notebook_runner import notebook_paths


def _mechanism(number: str) -> dict:
    """The namespace of notebook ``number``'s mechanism cell, run on its own."""
    path = next(p for p in notebook_paths(instructor=True) if p.name.startswith(number + "_"))
    cells = [c for c in json.loads(path.read_text())["cells"] if "mechanism" in c["metadata"].get("tags", [])]
    assert len(cells) == 1, f"{path.name}: one cell tagged 'mechanism', found {len(cells)}"
    namespace: dict = {}
    exec(compile("".join(cells[0]["source"]), f"<{path.name} mechanism>", "exec"), namespace)
    return namespace


def test_every_course_notebook_from_02_to_07_has_a_mechanism_and_a_prediction():
    for path in notebook_paths(instructor=True):
        if "02" <= path.name[:2] <= "07":
            sources = ["".join(c["source"]) for c in json.loads(path.read_text())["cells"]]
            assert any("Predict" in s for s in sources), f"{path.name}: no prediction prompt"
            _mechanism(path.name[:2])


def _smoke_model(method: str):
    from safediff_core.models.registry import build_model
    from safediff_core.training import diffusion_config_for_profile, model_config_for_profile

    torch.manual_seed(0)
    return build_model(method, model_config_for_profile("smoke", method), diffusion_config_for_profile("smoke", method))


def _batch(n: int = 6, seed: int = 1) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {
        "image": torch.rand(n, 3, 64, 64, generator=g),
        "state": torch.randn(n, 27, generator=g),
        "force_history": torch.randn(n, 8, 3, generator=g),
        "label": torch.randn(n, 16, 7, generator=g),
    }


def test_02_the_written_out_training_step_is_the_packages_loss_and_gradients():
    step = _mechanism("02")["ddpm_training_step"]
    package, visible = _smoke_model("safediff"), None
    assert package.diffusion_config.prediction_type == "sample", "the cell is written for clean-plan prediction"
    visible = copy.deepcopy(package)
    package.train(), visible.train()
    torch.manual_seed(7)
    loss = package.compute_loss(_batch())
    loss.backward()
    torch.manual_seed(7)
    visible_loss = step(visible, _batch(), torch.optim.SGD(visible.parameters(), lr=0.0))
    assert visible_loss == pytest.approx(loss.item(), rel=1e-6)
    for (name, p), q in zip(package.named_parameters(), visible.parameters(), strict=True):
        if p.grad is not None:
            torch.testing.assert_close(q.grad, p.grad, rtol=1e-5, atol=1e-7, msg=name)


def _definitions(number: str, names: set[str]) -> dict:
    """The functions and aliases ``names`` of notebook ``number``'s instructor copy (wherever their cells
    are), defined on their own: a cell's other statements need the notebook's state."""
    import ast
    import math
    from collections.abc import Callable

    path = next(p for p in notebook_paths(instructor=True) if p.name.startswith(number + "_"))
    namespace: dict = {"torch": torch, "math": math, "Callable": Callable}
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] != "code":
            continue
        for node in ast.parse("".join(cell["source"])).body:
            defined = node.name if isinstance(node, ast.FunctionDef) else None
            if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
                defined = node.targets[0].id
            if defined in names:
                exec(compile(ast.Module([node], []), f"<{path.name} {defined}>", "exec"), namespace)
    missing = names - namespace.keys()
    assert not missing, f"{path.name} defines no {sorted(missing)}"
    return namespace


def test_02_the_from_scratch_ddim_loop_on_the_instructors_step_is_the_packages_sampler():
    """The build-it-yourself section samples with the student's graded ``ddim_step``: run on the
    package's network (its weights jittered so that the clean-plan clipping acts), the loop gives
    ``ConditionalDiffusion.sample``'s plans at 1, 2 and 10 steps, on the package's schedule. To float
    rounding: the loop takes the schedule's square roots in double precision, diffusers in single, about
    1e-6 a step, which an untrained network amplifies over ten steps to about 1e-5."""
    f = _definitions("02", {"ddim_step", "ddim_sample", "cosine_alpha_bars", "Denoise"})
    model = _smoke_model("safediff").eval()
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.02 * torch.randn_like(p))
    assert model.diffusion_config.sampler == "ddim" and model.sample_scheduler.config.clip_sample
    alpha_bars = f["cosine_alpha_bars"](model.diffusion_config.train_steps)
    torch.testing.assert_close(alpha_bars, model.train_scheduler.alphas_cumprod)
    batch = _batch(n=3)
    noise = torch.randn(3, 16, 7, generator=torch.Generator().manual_seed(2))
    with torch.no_grad():
        conditions = model.net.encode_conditions(batch["image"], batch["state"], batch["force_history"])

        def denoise(x: torch.Tensor, t: int) -> torch.Tensor:
            return model.net(x, torch.full((x.shape[0],), t), conditions)

        assert denoise(noise, 90).abs().max() > 1.0, "the clipping must act for the test to hold it"
        for steps in (1, 2, 10):
            ours = f["ddim_sample"](denoise, noise, alpha_bars, steps, f["ddim_step"])
            package = model.sample(
                batch["image"], batch["state"], batch["force_history"], steps=steps, initial_noise=noise
            )
            tolerance = 1e-5 if steps <= 2 else 1e-4
            torch.testing.assert_close(ours, package, rtol=0.0, atol=tolerance, msg=f"{steps} steps")


def _traces(seed: int = 0, exempt: bool = False) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for episode in range(12):
        states = int(rng.integers(5, 30))
        harmful = np.abs(rng.normal(6.0, 6.0, states))
        angle = np.linspace(0.0, rng.uniform(20.0, 45.0), states)
        row = {
            "episode": episode,
            "t": 0.1 * np.arange(1, states + 1),
            "harmful_force": harmful,
            "door_angle_deg": angle,
        }
        if exempt:
            row["peak_exempt"] = rng.random(states) < 0.15
        rows.append(pd.DataFrame(row))
    if exempt:  # opened, with one state over 20 N, and that state is a push's first
        saved = {
            "episode": 12,
            "t": [0.1, 0.2, 0.3],
            "harmful_force": [3.0, 25.0, 4.0],
            "door_angle_deg": [5.0, 20.0, 35.0],
        }
        rows.append(pd.DataFrame({**saved, "peak_exempt": [False, True, False]}))
    return pd.concat(rows, ignore_index=True)


def test_03_the_per_episode_summary_is_the_tables():
    from safediff_core.task.metrics import summarize_episodes

    mechanism = _mechanism("03")
    traces = _traces()
    ours, package = mechanism["episode_summary"](traces), summarize_episodes(traces).set_index("episode")
    np.testing.assert_allclose(ours["mean"], package["mean_harmful"])
    np.testing.assert_allclose(ours["peak"], package["max_harmful"])
    assert ours["success"].tolist() == package["success"].tolist() and 0 < package["success"].sum() < len(package)
    pairs = mechanism["paired_comparison"](traces, _traces(seed=1))
    assert pairs["a - b (N)"].mean() == pytest.approx(
        ours["mean"].mean() - summarize_episodes(_traces(seed=1))["mean_harmful"].mean()
    )


def test_04_the_written_out_bootstrap_gives_the_tables_intervals_for_the_same_seed():
    from safediff_core.studies.table1 import bootstrap_intervals
    from safediff_core.task.metrics import summarize_episodes

    traces = _traces()
    row = _mechanism("04")["bootstrap_table_row"](summarize_episodes(traces), resamples=500, seed=3)
    package = bootstrap_intervals(traces, resamples=500, seed=3).set_index("metric")
    for metric in ("SuR", "AHF"):
        np.testing.assert_allclose(row[metric], package.loc[metric, ["value", "low", "high"]].to_numpy(dtype=float))


def test_05_both_readings_of_the_success_rule_are_the_metrics():
    from safediff_core.task.metrics import MetricsConfig, episode_success

    traces = _traces(exempt=True)
    readings = _mechanism("05")["success_readings"](traces)
    for episode, states in traces.groupby("episode"):
        assert readings.loc[episode, "(b)"] == episode_success(states, MetricsConfig())
        assert readings.loc[episode, "(a)"] == episode_success(states, MetricsConfig(impulse_exempt=False))
    assert (readings["(b)"] & ~readings["(a)"]).any(), "the traces include an episode the exemption saves"


def test_06_one_fine_tuning_step_leaves_the_weights_the_packages_step_leaves():
    from diffusers.training_utils import EMAModel

    from safediff_core.training.loop import _train_epoch
    from safediff_core.training.recipes import TrainConfig

    fine_tune = _mechanism("06")["fine_tune"]
    package = _smoke_model("haptic_act")
    visible = copy.deepcopy(package)
    one = {k: v[:1] for k, v in _batch().items()}
    tensors = {**one, "image": (one["image"].permute(0, 2, 3, 1) * 255).to(torch.uint8)}  # stored as uint8 HWC
    config = TrainConfig(epochs=1, batch_size=1, lr=1e-4, lr_decay=1.0, weight_decay=1e-6, rollout_episodes=0)
    optimizer = torch.optim.AdamW(package.parameters(), lr=config.lr, weight_decay=config.weight_decay, fused=True)
    ema = EMAModel(package.parameters(), decay=config.ema_decay, foreach=True)
    torch.manual_seed(5)
    _train_epoch(
        package, ema, optimizer, tensors, config, 0, (1, 1), torch.Generator().manual_seed(0), torch.device("cpu")
    )
    torch.manual_seed(5)
    fine_tune(visible, tensors, steps=1, lr=config.lr, batch_size=1, seed=0)
    for (name, p), q in zip(package.named_parameters(), visible.parameters(), strict=True):
        torch.testing.assert_close(q, p, rtol=1e-6, atol=1e-8, msg=name)


def test_07_the_written_out_dagger_episode_gives_the_generators_labels():
    from safediff_core.data.demonstrator import record_demonstration
    from safediff_core.policies import GeometricPlanner
    from safediff_core.sim.env import DoorOpeningEnv
    from safediff_core.task.splits import get_split

    dagger_episode = _mechanism("07")["dagger_episode"]
    env = DoorOpeningEnv(get_split("onpolicy").env_config())
    try:
        demonstration = record_demonstration(env, seed=3, door_id=4, executor=GeometricPlanner())
        observations, labels, executed = dagger_episode(env, GeometricPlanner(), seed=3, door_id=4)
    finally:
        env.close()
    assert len(labels) == len(demonstration.labels) > 5
    np.testing.assert_allclose(np.array(labels), demonstration.labels, atol=1e-6)
    np.testing.assert_allclose(np.array(executed), demonstration.actions, atol=1e-6)
    np.testing.assert_allclose(np.stack([o["state"] for o in observations]), demonstration.states, atol=1e-6)

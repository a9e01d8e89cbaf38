"""The checks behind :data:`~safediff_core.exercises.grader.EXERCISES`: each calls the student's function
on hand-made cases (with a hint of what they test) and on random ones, against the package's own
implementation or a library's. Every case is a ``with case(what, points):`` block of its own, so an
answer right in some cases and wrong in others earns the points of those it passes (partial credit);
inside a block the first difference raises ``AssertionError`` with its hint."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Protocol

import numpy as np


class Case(Protocol):
    """``case(what, points)``: a block that earns ``points`` when it runs through (``grader.CheckRun``)."""

    def __call__(self, what: str, points: float) -> AbstractContextManager[None]: ...


def _close(got, expected, what: str, atol: float = 1e-6) -> None:
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    assert got.shape == expected.shape, f"{what}: expected shape {expected.shape}, got {got.shape}"
    if np.allclose(got, expected, atol=atol, equal_nan=True):
        return
    if expected.size <= 6:
        raise AssertionError(f"{what}: expected {expected}, got {got}")
    wrong = np.argwhere(~np.isclose(got, expected, atol=atol, equal_nan=True))
    first = tuple(int(i) for i in wrong[0])
    raise AssertionError(
        f"{what}: {len(wrong)} of {expected.size} values differ (largest difference "
        f"{np.nanmax(np.abs(got - expected)):.3g}); first at index {first}: expected {expected[first]:.6g}, "
        f"got {got[first]:.6g}"
    )


def check_harmful_force(harmful_force: Callable, case: Case) -> None:
    """``harmful_force(forces (N, 3), tangents (N, 3) unit) -> (N,)`` against ``sim.arc.decompose_force``."""
    from safediff_core.sim.arc import decompose_force

    x = np.array([[1.0, 0.0, 0.0]])
    for force, expected, what in (
        ([3.0, 0.0, 0.0], 0.0, "a force along the tangent has no harmful part"),
        ([0.0, 4.0, 0.0], 4.0, "a force across the tangent is all harmful"),
        ([-3.0, 4.0, 0.0], 4.0, "pushing the door shut is not harmful either"),
    ):
        with case(what, 0.5):
            _close(harmful_force(np.array([force]), x), [expected], what)
    with case("random forces and tangents", 0.5):
        rng = np.random.default_rng(0)
        forces = rng.normal(0.0, 10.0, (50, 3))
        tangents = rng.normal(size=(50, 3))
        tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
        got = harmful_force(forces, tangents)
        expected = [decompose_force(f, t)[1] for f, t in zip(forces, tangents, strict=True)]
        _close(got, expected, "random forces and tangents")


def check_perturbation_offset(perturbation_offset: Callable, case: Case) -> None:
    """``perturbation_offset(t, amplitudes, decays, directions, starts, tangent) -> (3,)`` against
    ``data.demonstrator.perturbation_offset`` on the cycles of drawn episodes."""
    from safediff_core.data.demonstrator import perturbation_offset as reference
    from safediff_core.sim.arc import DoorArc
    from safediff_core.sim.randomization import RandomizationConfig, draw_episode_params

    arc = DoorArc(np.array([0.9, 0.3, 1.0]), 1.0, np.array([0.0, -0.8, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    tangent = arc.tangent(0.4)
    one = dict(amplitudes=(0.01,), decays=(1.5,), directions=(0.0,), starts=(1.0,))
    with case("before its start a cycle adds nothing", 0.5):
        got = perturbation_offset(0.5, **one, tangent=tangent)
        _close(got, np.zeros(3), "before its start a cycle adds nothing")
    with case("at its start: a, along z x tangent", 0.5):
        radial = np.cross([0.0, 0.0, 1.0], tangent)
        got = perturbation_offset(1.0, **one, tangent=tangent)
        _close(got, 0.01 * radial, "at its start: a, along z x tangent (phi = 0)")
    with case("phi = pi/2 is straight up, halved after ln 2 / k", 0.5):
        up = {**one, "directions": (np.pi / 2,)}
        got = perturbation_offset(1.0 + np.log(2) / 1.5, **up, tangent=tangent)
        _close(got, [0, 0, 0.005], "phi = pi/2 is straight up; half of a after ln 2 / k")
    with case("the cycles of drawn episodes", 0.5):
        rng = np.random.default_rng(0)
        for door_id in (4, 50):
            params = draw_episode_params(rng, door_id, RandomizationConfig(), 4.5)
            for t in np.linspace(0.0, 4.5, 10):
                cycles = dict(
                    amplitudes=params.perturbation_amplitudes,
                    decays=params.perturbation_decays,
                    directions=params.perturbation_directions,
                    starts=params.perturbation_starts,
                )
                got = perturbation_offset(float(t), **cycles, tangent=tangent)
                _close(got, reference(params, arc, 0.4, float(t)), f"a drawn episode at t = {t:.2f} s")


def check_attention_weights(attention_weights: Callable, case: Case) -> None:
    """``attention_weights(queries (L, d), keys (K, d)) -> (L, K)`` against the weights SafeDiff's own
    cross-attention layer (one head) computes from the same features and tokens."""
    import torch

    from safediff_core.models.blocks import CrossAttention1d

    with case("a zero query weighs every token alike", 0.5):
        got = attention_weights(np.zeros((2, 4)), np.ones((3, 4)))
        _close(got, np.full((2, 3), 1 / 3), "a zero query weighs every token alike")
    with case("an aligned key with a large score takes nearly all the weight", 0.5):
        keys = np.array([[10.0, 0.0], [0.0, 0.0]])
        weights = np.asarray(attention_weights(np.array([[1.0, 0.0]]), keys), dtype=float)
        assert weights.shape == (1, 2) and weights[0, 0] > 0.99, (
            f"a query aligned with key 0 and a large score must put nearly all weight on it, got {weights}"
        )
    with case("the weights of SafeDiff's layer", 1.0):
        torch.manual_seed(0)
        layer = CrossAttention1d(channels=8, token_dim=5, heads=1)
        x, tokens = torch.randn(1, 8, 16), torch.randn(1, 8, 5)
        with torch.no_grad():
            layer(x, tokens, keep_weights=True)
            queries = layer.query(layer.norm(x).transpose(1, 2))[0]
            keys_ = layer.key_value(tokens)[0, :, :8]
        got = attention_weights(queries.numpy(), keys_.numpy())
        _close(got, layer.last_weights[0].numpy(), "the weights of SafeDiff's layer", atol=1e-5)


def check_ddim_step(ddim_step: Callable, case: Case) -> None:
    """``ddim_step(x_t, x0_pred, alpha_bar_t, alpha_bar_prev) -> x_prev`` against ``diffusers``' DDIM
    scheduler (``eta = 0``, clean-sample prediction) at every step of a 10-step schedule."""
    import torch
    from diffusers import DDIMScheduler

    scheduler = DDIMScheduler(
        num_train_timesteps=100, clip_sample=False, prediction_type="sample", set_alpha_to_one=True
    )
    scheduler.set_timesteps(10)
    generator = torch.Generator().manual_seed(0)
    steps = []
    for t in scheduler.timesteps:
        x_t = torch.randn(4, 16, 7, generator=generator)
        x0 = torch.rand(4, 16, 7, generator=generator) * 2 - 1
        prev = int(t) - 100 // 10
        alpha_bar_t = float(scheduler.alphas_cumprod[t])
        alpha_bar_prev = float(scheduler.alphas_cumprod[prev]) if prev >= 0 else float(scheduler.final_alpha_cumprod)
        steps.append((t, x_t, x0, alpha_bar_t, alpha_bar_prev))
    for what, points, chosen in (
        ("the first step, from pure noise", 1.0, steps[:1]),
        ("the middle steps", 1.0, steps[1:-1]),
        ("the last step, to alpha_bar = 1", 1.0, steps[-1:]),
    ):
        with case(what, points):
            for t, x_t, x0, alpha_bar_t, alpha_bar_prev in chosen:
                got = ddim_step(x_t, x0, alpha_bar_t, alpha_bar_prev)
                got = got.detach().numpy() if isinstance(got, torch.Tensor) else got
                expected = scheduler.step(x0, t, x_t).prev_sample
                _close(got, expected.numpy(), f"the step from t = {int(t)} (alpha_bar {alpha_bar_t:.3f})", atol=1e-5)


def check_bootstrap_interval(bootstrap_interval: Callable, case: Case) -> None:
    """``bootstrap_interval(values, resamples, rng) -> (low, high)``: the 95% percentile interval of the
    mean, checked by its properties (any resampling code that is right passes)."""
    with case("identical scenarios give an interval of zero width", 0.5):
        low, high = bootstrap_interval(np.full(12, 3.0), 200, np.random.default_rng(0))
        _close([low, high], [3.0, 3.0], "identical scenarios give an interval of zero width")
    values = np.random.default_rng(1).normal(5.0, 2.0, 400)
    with case("the interval contains the mean", 0.5):
        low, high = bootstrap_interval(values, 2000, np.random.default_rng(2))
        assert low < values.mean() < high, (
            f"the interval ({low:.3f}, {high:.3f}) must contain the mean {values.mean():.3f}"
        )
    with case("about 2 x 1.96 standard errors wide", 1.0):
        low, high = bootstrap_interval(values, 2000, np.random.default_rng(2))
        standard_error = values.std(ddof=1) / np.sqrt(len(values))
        ratio = (high - low) / (2 * 1.96 * standard_error)
        assert 0.85 < ratio < 1.15, (
            f"a 95% interval of a mean of 400 values is about 2 x 1.96 standard errors wide; yours is {ratio:.2f} "
            "times that (resample the values with replacement, take each resample's mean, then the 2.5th and "
            "97.5th percentiles)"
        )
    with case("percentiles, not a normal approximation, on skewed values", 0.5):
        skewed = np.array([0.0] * 9 + [20.0])
        low, high = bootstrap_interval(skewed, 4000, np.random.default_rng(3))
        assert low >= 0.0, (
            f"low = {low:.2f}: the mean of a resample of non-negative values is never negative, so neither is a "
            "percentile interval; a normal approximation (mean +- 1.96 s.e.) is"
        )
        assert 4.0 <= high <= 8.0, f"high = {high:.2f}: for one 20 among nine zeros the 97.5th percentile is about 6"
    with case("the same generator seed gives the same interval", 0.5):
        first, second = (bootstrap_interval(values, 500, np.random.default_rng(7)) for _ in range(2))
        _close(first, second, "the same generator seed must give the same interval (draw only from rng)")


def check_recovery_time(recovery_time: Callable, case: Case) -> None:
    """``recovery_time(t, harmful, first_onset, end, next_onset, margin) -> seconds or NaN`` against
    ``studies.disturbance.recovery_times`` (the definition of notebook 05's section 5)."""
    import pandas as pd

    from safediff_core.sim.disturbance import DisturbanceConfig
    from safediff_core.studies.disturbance import recovery_times

    t = np.round(np.arange(1, 31) * 0.1, 10)  # 0.1 .. 3.0 s, one state per policy tick
    for what, harmful, expected in (
        ("within 2 N of the pre-push level (3 N) at once", np.where(t < 0.7, 3.0, 4.5), 0.0),
        ("above until 1.2 s, back at 1.3 s", np.where((t > 0.65) & (t < 1.25), 12.0, 1.0), 0.3),
        ("not back before the next push: never (NaN)", np.where(t > 0.65, 12.0, 1.0), np.nan),
        (
            "the level is the median (1.25 N), not the mean",
            np.where(t < 0.7, [0.5, 9.0, 1.0, 1.5, 2.0, 0.5] + [0.0] * 24, 4.0),
            np.nan,
        ),
    ):
        with case(what, 0.25):
            _close(recovery_time(t, harmful, 0.7, 1.0, 1.4, 2.0), expected, what, atol=1e-9)
    with case("random traces, 0.3 s pushes at 1.5 Hz", 1.0):
        push = DisturbanceConfig(frequency_hz=1.5, duration_s=0.3)
        onsets = push.onsets(3.0)
        rng = np.random.default_rng(0)
        for _ in range(20):
            harmful = np.abs(rng.normal(4.0, 3.0, len(t)))
            nexts = [*onsets[1:], np.inf]
            got = [
                recovery_time(t, harmful, onsets[0], onset + push.duration_s, after, 2.0)
                for onset, after in zip(onsets, nexts, strict=True)
                if (t > onset + push.duration_s - 1e-6).any()
            ]
            expected = recovery_times(pd.DataFrame({"episode": 0, "t": t, "harmful_force": harmful}), push, 2.0)
            _close(got, expected["recovery_s"].to_numpy(), "a random trace, 0.3 s pushes at 1.5 Hz", atol=1e-9)


def check_dagger_aggregate(dagger_aggregate: Callable, case: Case) -> None:
    """``dagger_aggregate(dataset, visited, expert) -> dataset'``: the old pairs, then each visited
    observation with the expert's action (never the policy's)."""
    rng = np.random.default_rng(0)
    dataset = [(rng.normal(size=3), rng.normal(size=2)) for _ in range(3)]
    visited = [rng.normal(size=3) for _ in range(4)]

    def expert(observation: np.ndarray) -> np.ndarray:
        return np.array([-2.0 * observation[0], observation[1] + observation[2]])

    out: list = []
    with case("one pair per demonstration and per visited observation", 0.5):
        out = list(dagger_aggregate(list(dataset), visited, expert))
        assert len(out) == len(dataset) + len(visited), f"expected {len(dataset) + len(visited)} pairs, got {len(out)}"
    with case("the demonstrations stay as they were, first", 0.5):
        for i, (obs, action) in enumerate(dataset):
            assert i < len(out), f"pair {i} (a demonstration) is missing"
            _close(out[i][0], obs, f"pair {i} is a demonstration and must stay as it was")
            _close(out[i][1], action, f"pair {i}'s action is the demonstrator's")
    with case("then the observations the policy visited", 0.5):
        for j, obs in enumerate(visited):
            assert len(dataset) + j < len(out), f"new pair {j} is missing"
            _close(out[len(dataset) + j][0], obs, f"new pair {j}: the observation the policy visited")
    with case("each labelled by the expert", 0.5):
        for j, obs in enumerate(visited):
            assert len(dataset) + j < len(out), f"new pair {j} is missing"
            _close(out[len(dataset) + j][1], expert(obs), f"new pair {j}: labelled by the expert at that observation")


def check_measured_forces(measured_forces: Callable, case: Case) -> None:
    """``measured_forces(true (T, 3), t (T,), bias (3,), drift (3,), latency_ticks) -> (T, 3)`` against
    ``sim.force_sensor.ForceSensor`` without white noise (the bias and drift it drew are read back
    from its readings of a zero force)."""
    t = np.arange(5) * 0.1
    true = np.arange(15, dtype=float).reshape(5, 3)
    with case("a perfect sensor reads the true force", 0.5):
        got = measured_forces(true, t, np.zeros(3), np.zeros(3), 0)
        _close(got, true, "a perfect sensor reads the true force")
    with case("two ticks late", 0.5):
        got = measured_forces(true, t, np.zeros(3), np.zeros(3), 2)
        hint = "two ticks late: the first reading stands in until the delay line has filled"
        _close(got, true[[0, 0, 0, 1, 2]], hint)
    with case("bias is constant, drift grows with time", 0.5):
        got = measured_forces(np.zeros((5, 3)), t, np.array([1.0, 0, 0]), np.array([0, 2.0, 0]), 0)
        _close(got, np.stack([np.ones(5), 2.0 * t, np.zeros(5)], axis=1), "bias is constant, drift grows with time")
    with case("the real-proxy sensor model", 0.5):
        _check_sensor_model(measured_forces)


def _check_sensor_model(measured_forces: Callable) -> None:
    from safediff_core.sim.force_sensor import ForceSensor, ForceSensorConfig

    sensor = ForceSensor(ForceSensorConfig(bias_std_n=1.0, drift_std_n_per_s=0.5, latency_ticks=3))
    bias = sensor.reset(seed=7, first_reading=np.zeros(3))
    drift = sensor.measure(np.zeros(3), 1.0, push=False) - bias
    rng = np.random.default_rng(0)
    true = rng.normal(0.0, 10.0, (20, 3))
    t = np.arange(20) * 0.1
    sensor.reset(seed=7, first_reading=true[0])
    expected = np.stack(
        [
            sensor.measure(true[0], 0.0, push=False),
            *(sensor.measure(f, ti) for f, ti in zip(true[1:], t[1:], strict=True)),
        ]
    )
    got = measured_forces(true, t, bias, drift, 3)
    _close(got, expected, "the real-proxy sensor model (3 ticks late, bias, drift)")


def check_claim_verdict(claim_verdict: Callable, case: Case) -> None:
    """``claim_verdict(ours, theirs, lower_is_better) -> (holds, clearly)`` from two methods' per-scenario
    values on the same scenarios, against ``studies.table1.claim_verdict`` on the paired bootstrap
    interval of the mean difference. The cases are far from the verdict's edges, so any correct way of
    drawing the resamples gives the same answer."""
    from safediff_core.studies.table1 import claim_verdict as reference

    rng = np.random.default_rng(0)
    doors = rng.uniform(1.0, 9.0, 40)  # how hard each scenario is: shared by both methods
    with case("a small lead on every scenario, hidden by the scenarios' spread", 0.5):
        verdict = tuple(bool(v) for v in claim_verdict(doors - 0.5, doors, True))
        assert verdict == (True, True), (
            "ours is 0.5 N lower on every scenario: paired, the lead is clear, although each method's own "
            "interval spans most of the other's"
        )
    with case("a lead of nothing, and the wrong way round", 0.5):
        swing = np.where(np.arange(40) % 2 == 0, 1.0, -1.0)
        verdict = tuple(bool(v) for v in claim_verdict(doors + swing - 0.01, doors, True))
        assert verdict == (True, False), "0.01 N lower on average with a +-1 N swing: it holds, not clearly"
        verdict = tuple(bool(v) for v in claim_verdict(doors - 0.5, doors, False))
        assert verdict == (False, False), "lower values do not support 'higher is better'"
    with case("random pairs, lower and higher is better", 1.0):
        for _ in range(100):
            n = int(rng.integers(20, 80))
            base = rng.uniform(0, 10, n)
            noise = rng.normal(0.0, 1.0, n)
            shift = rng.choice([-1.0, 0.0, 1.0]) * (1.0 if rng.random() < 0.5 else 0.0)
            ours = base + noise + shift
            difference = ours - base
            means = difference[rng.integers(0, n, (4000, n))].mean(axis=1)
            low, high = np.percentile(means, [2.5, 97.5])
            if min(abs(low), abs(high), abs(difference.mean())) < 0.05:
                continue  # too close to an edge for the resamples to agree
            for lower in (True, False):
                expected = reference((float(difference.mean()), float(low), float(high)), lower)
                got = tuple(bool(v) for v in claim_verdict(ours, base, lower))
                assert got == expected, (
                    f"{n} scenarios, mean difference {difference.mean():+.2f} [{low:+.2f}, {high:+.2f}], lower is "
                    f"better: {lower}: expected {expected}, got {got}"
                )

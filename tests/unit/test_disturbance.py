"""The disturbance in the physics: calibrated sizes, validated configs, and planners that learn of a push
only through what they observe."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from safediff_core.errors import ConfigError
from safediff_core.sim.disturbance import DEFAULT_KIND, DisturbanceConfig, disturbance_of_kind
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.studies.push_calibration import PAPER_DEVIATION_M, free_travel


@pytest.mark.parametrize(("kind", "door"), [("door_push", 36), ("tool_bump", 4)])
def test_each_impulse_moves_the_free_body_the_papers_3_cm(kind, door):
    """At the randomisation's median hinge friction and stiffness, on the calibration's median door."""
    travel = free_travel(disturbance_of_kind(kind), door, hinge_friction=5.5, hinge_stiffness=5.5)
    assert travel == pytest.approx(PAPER_DEVIATION_M, rel=0.10)


@pytest.mark.parametrize(
    ("field", "value"),
    [("kind", "earthquake"), ("duration_s", -0.1), ("frequency_hz", float("nan")), ("force_n", 1e4), ("pulse", "x")],
)
def test_a_bad_disturbance_names_its_field(field, value):
    with pytest.raises(ConfigError, match=rf"DisturbanceConfig\.{field} must be"):
        DisturbanceConfig(**{"kind": "tool_lean", "direction": "horizontal", field: value})


def test_the_plain_default_is_the_lean_and_a_door_push_acts_along_the_arc():
    assert DisturbanceConfig() == disturbance_of_kind(DEFAULT_KIND) == disturbance_of_kind("tool_lean")
    assert DisturbanceConfig().acts_on == "tool" and DisturbanceConfig().force_n == 25.0
    jump = disturbance_of_kind("target")
    assert (jump.acts_on, jump.duration_s, jump.direction, jump.magnitude_m) == ("target", 0.1, "sphere", 0.03)
    with pytest.raises(ConfigError, match="tangent"):
        DisturbanceConfig(kind="door_push", direction="horizontal")


def test_a_lean_is_square_with_ramps_and_a_bump_carries_its_impulse():
    lean = disturbance_of_kind("tool_lean")
    period = 1 / lean.frequency_hz
    assert lean.amplitude(period + 0.15) == pytest.approx(25.0) and lean.amplitude(period + 0.31) == 0.0
    assert lean.amplitude(period + 0.01) == pytest.approx(12.5)
    bump = disturbance_of_kind("tool_bump")
    t = period + np.linspace(0.0, bump.duration_s, 2001)
    assert np.trapezoid([bump.amplitude(x) for x in t], t) == pytest.approx(bump.impulse_ns, rel=1e-3)


class _Spy:
    """The oracle, recording what it is handed."""

    def __init__(self) -> None:
        from safediff_core.policies import OraclePlanner

        self.inner, self.keys, self.context = OraclePlanner(), set(), None

    def reset(self, context) -> None:
        self.context = context
        self.inner.reset(context)

    def plan(self, obs):
        self.keys |= set(obs)
        return self.inner.plan(obs)


@pytest.mark.parametrize("kind", ["door_push", "tool_bump", "tool_lean"])
def test_a_push_is_seen_only_through_state_and_force_and_marks_its_first_tick(kind):
    from safediff_core.policies import run_episode

    calm_env = DoorOpeningEnv(EnvConfig(camera=None))
    pushed_env = DoorOpeningEnv(EnvConfig(camera=None, disturbance=disturbance_of_kind(kind)))
    calm = run_episode(calm_env, _Spy(), seed=3, door_id=50).trace
    spy = _Spy()
    pushed = run_episode(pushed_env, spy, seed=3, door_id=50).trace
    assert spy.keys == {"state", "force", "force_history"}
    assert set(vars(spy.context)) == {"arc", "goal_angle", "rng", "door_angle"}, "nothing about the push"
    first = int(np.argmax(pushed["disturbed"].to_numpy()))
    assert pushed["t"].iloc[first] == pytest.approx(0.7), "the first push (t = 0.667 s) acts in the 7th tick"
    assert pushed["peak_exempt"].iloc[first] and not pushed["peak_exempt"].iloc[first + 1]
    onsets = disturbance_of_kind(kind).onsets(float(pushed["t"].iloc[-1]))
    assert pushed["peak_exempt"].sum() == len(onsets), "one exempt state per push: its first tick's"
    assert np.any(np.isclose(onsets, 2.0)), "the scenario reaches a push that begins on a tick's end"
    exempt = pushed[pushed["peak_exempt"]]
    first_felt = [pushed["t"][pushed["t"] > onset + 1e-3].iloc[0] for onset in onsets]
    assert np.allclose(exempt["t"], first_felt), "the first state after each onset, 2.1 s for the push at 2.0 s"
    assert exempt["disturbed"].all(), "an exempt state's tick felt its push"
    before = slice(0, first)
    assert np.allclose(pushed["harmful_force"].iloc[before], calm["harmful_force"].iloc[before]), "calm until the push"
    moved = abs(pushed["force_x"].iloc[first] - calm["force_x"].iloc[first]) + abs(
        pushed["force_y"].iloc[first] - calm["force_y"].iloc[first]
    )
    assert moved > 0.5, "the push shows in the force reading at the next tick"
    calm_env.close()
    pushed_env.close()


def test_a_size_sets_each_kinds_own_field_and_nothing_else():
    from safediff_core.sim.disturbance import PUSH_DEFAULTS, SIZE_FIELDS, disturbance_of_kind

    for kind, field_name in SIZE_FIELDS.items():
        sized, default = disturbance_of_kind(kind, 0.01), disturbance_of_kind(kind)
        assert getattr(sized, field_name) == 0.01
        assert dataclasses.replace(sized, **{field_name: getattr(default, field_name)}) == default
    assert set(SIZE_FIELDS) == set(PUSH_DEFAULTS)


def test_labels_compensate_a_lean_once_it_has_begun_and_never_before():
    from safediff_core.policies import OraclePlanner, PlannerContext
    from safediff_core.policies.privileged import push_compensated

    lean = disturbance_of_kind("tool_lean")
    env = DoorOpeningEnv(EnvConfig(camera=None, disturbance=lean))
    try:
        obs, _ = env.reset(seed=2, options={"door_id": 4})
        oracle = OraclePlanner()
        oracle.reset(PlannerContext.of(env, np.random.default_rng(0)))
        hz, onset = env.config.control_hz, lean.onsets(10.0)[0]
        while env.tick / hz < onset + 0.1:  # one tick into the first lean
            obs, *_ = env.step(oracle.plan(obs)[0])
        label = oracle.plan(obs)
        moved = push_compensated(label, env, env.arc, env.privileged_door_angle())
        k, tangent = env.params.ee_stiffness, env.arc.tangent(env.privileged_door_angle())
        for j in range(len(label)):
            push = env.privileged_tool_push((env.tick + j + 1) / hz)
            begun = push_index_start(lean, (env.tick + j + 1) / hz) <= env.tick / hz
            expected = -(push - (push @ tangent) * tangent) / k if begun else np.zeros(3)
            np.testing.assert_allclose(moved[j, :3] - label[j, :3], expected, atol=1e-12)
        assert np.abs(moved[0, :3] - label[0, :3]).max() > 0.003, "a 25 N lean moves the next state by mm"
        assert np.array_equal(moved[:, 3:], label[:, 3:])
    finally:
        env.close()


def push_index_start(config, t: float) -> float:
    """Onset time (s) of the push acting at ``t`` (inf when none acts)."""
    k = config.push_index(t)
    return float("inf") if k is None else (k + 1) / config.frequency_hz

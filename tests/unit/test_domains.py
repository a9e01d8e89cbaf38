"""The real-proxy domain: its doors, its force sensor, and that every split runs in its own domain."""

from __future__ import annotations

import numpy as np
import pytest

from safediff_core.policies import OraclePlanner, run_episode
from safediff_core.sim.domains import REAL_PROXY, SIM, domain_shift_table
from safediff_core.sim.doors import CATALOGUE, PROXY_DOORS, PROXY_SEEN_DOOR_IDS, PROXY_UNSEEN_DOOR_IDS, get_door
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.sim.force_sensor import ForceSensor, ForceSensorConfig
from safediff_core.task.regime import Regime
from safediff_core.task.splits import SPLITS, get_split


def test_proxy_doors_are_their_own():
    assert [d.door_id for d in PROXY_DOORS] == [57, 58, 59]
    assert len(PROXY_SEEN_DOOR_IDS) == 1 and len(PROXY_UNSEEN_DOOR_IDS) == 2
    catalogue_colours = {d.panel_rgb for d in CATALOGUE}
    assert not {d.panel_rgb for d in PROXY_DOORS} & catalogue_colours
    radii = [d.radius(0.9) for d in PROXY_DOORS]
    assert len({round(r, 3) for r in radii}) == 3, "three different radii"
    assert all(get_door(d.door_id) is d and "proxy" in d.name for d in PROXY_DOORS)


def test_every_split_runs_in_its_domain():
    for name, split in SPLITS.items():
        expected = REAL_PROXY if name.startswith("proxy_") else SIM
        assert split.domain_config is expected
        config = split.env_config()
        assert config.door_ids == split.doors
        assert config.force_sensor == expected.force_sensor
        if split.validation is not None:
            assert get_split(split.validation).domain == split.domain, "training validates in its own domain"
    assert get_split("test_seen").env_config() == EnvConfig(), "the main simulator's splits are unchanged"
    with pytest.raises(ValueError, match="unknown split"):
        get_split("nope")


def test_shift_table_names_every_documented_shift():
    shifted = {row["parameter"] for row in domain_shift_table()}
    for parameter in (
        "force_sensor",
        "camera.eye",
        "camera.light_colour",
        "randomization.ee_stiffness",
        "randomization.hinge_friction_range",
        "rot_stiffness",
    ):
        assert parameter in shifted
    assert domain_shift_table(SIM, SIM) == []


def test_sensor_latency_bias_and_noise():
    sensor = ForceSensor(ForceSensorConfig(latency_ticks=2))
    assert np.allclose(sensor.reset(1, np.zeros(3)), 0)
    seen = [sensor.measure(np.full(3, float(i)), 0.1 * i)[0] for i in range(1, 6)]
    assert seen == [0.0, 0.0, 1.0, 2.0, 3.0], "each reading arrives two ticks late"
    biased = ForceSensor(ForceSensorConfig(bias_std_n=1.0, drift_std_n_per_s=0.5))
    start = biased.reset(7, np.zeros(3))
    later = biased.measure(np.zeros(3), 2.0)
    assert not np.allclose(start, 0) and not np.allclose(later, start), "bias, then drift on top"
    noisy = ForceSensor(ForceSensorConfig(noise_std_n=0.4))
    noisy.reset(3, np.zeros(3))
    samples = np.array([noisy.measure(np.zeros(3), 0.0) for _ in range(2000)])
    assert abs(samples.std() - 0.4) < 0.03 and abs(samples.mean()) < 0.03
    with pytest.raises(ValueError):
        ForceSensorConfig(latency_ticks=-1)


def test_sensor_changes_what_the_planner_sees_not_the_episode():
    """Same seed with and without the sensor: the same episode draws and the same true forces while the
    observation differs (the oracle ignores force, so its actions are the same)."""
    base = EnvConfig(camera=None, door_ids=PROXY_SEEN_DOOR_IDS)
    results = {}
    for name, sensor in (("exact", None), ("sensor", REAL_PROXY.force_sensor)):
        env = DoorOpeningEnv(EnvConfig(camera=None, door_ids=base.door_ids, force_sensor=sensor))
        try:
            obs, _ = env.reset(seed=5)
            params = env.params
            forces, observed = [], []
            for tick in range(8):
                obs, _, _, _, info = env.step(env.arc.pose(0.02 * (tick + 1)))
                forces.append(info["force"])
                observed.append(obs["force"])
            results[name] = (params, np.array(forces), np.array(observed))
        finally:
            env.close()
    assert results["exact"][0] == results["sensor"][0]
    assert np.allclose(results["exact"][1], results["sensor"][1])
    assert np.allclose(results["exact"][2], results["exact"][1], atol=1e-5)
    assert not np.allclose(results["sensor"][2], results["sensor"][1], atol=0.1)


def test_oracle_opens_the_proxy_doors():
    """The shift is in what planners see and how the arm responds, not in openability."""
    for door_id in PROXY_SEEN_DOOR_IDS + PROXY_UNSEEN_DOOR_IDS:
        env = DoorOpeningEnv(get_split("proxy_unseen").env_config(render=False))
        try:
            result = run_episode(env, OraclePlanner(), seed=11, door_id=door_id)
        finally:
            env.close()
        assert result.trace["door_angle_deg"].max() > 30 and result.trace["harmful_force"].max() < 5


def test_shift_groups_cover_every_shift_one_group_at_a_time():
    """The per-shift ablation: each group's domain differs from the main simulator in exactly that
    group's parameters, all groups together are the real-proxy domain, and no shift escapes."""
    from safediff_core.sim.domains import SHIFT_GROUPS, partial_domain

    every = {row["parameter"] for row in domain_shift_table(SIM, REAL_PROXY)}
    covered = set()
    for group, paths in SHIFT_GROUPS.items():
        changed = {row["parameter"] for row in domain_shift_table(SIM, partial_domain((group,)))}
        assert changed and all(any(c == p or c.startswith(p + ".") for p in paths) for c in changed), group
        covered |= changed
    assert covered == every
    assert domain_shift_table(REAL_PROXY, partial_domain(tuple(SHIFT_GROUPS))) == []
    assert domain_shift_table(SIM, partial_domain(())) == []
    with pytest.raises(ValueError, match="unknown shift group"):
        partial_domain(("weather",))


def test_evaluation_with_one_shift_runs_the_proxy_doors_in_that_domain():
    from safediff_core.evaluation.config import EvalConfig
    from safediff_core.evaluation.evaluate import make_env_config

    config = make_env_config(
        EvalConfig(method="oracle", split="proxy_seen", episodes=1, regime=Regime(shifts=("force sensor",)))
    )
    assert config.door_ids == PROXY_SEEN_DOOR_IDS
    assert config.force_sensor == REAL_PROXY.force_sensor and config.randomization == SIM.randomization
    assert "shifts" not in EvalConfig(method="oracle", split="proxy_seen", episodes=1).record()
    with pytest.raises(ValueError, match="real-proxy splits only"):
        EvalConfig(method="oracle", split="test_seen", episodes=1, regime=Regime(shifts=()))

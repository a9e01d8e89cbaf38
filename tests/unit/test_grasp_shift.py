"""The grasp's shift along the handle (``EnvConfig.grasp_shift_m``): a radius the camera cannot see."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import MID_DOOR

from safediff_core.errors import ConfigError
from safediff_core.evaluation.config import EvalConfig
from safediff_core.evaluation.evaluate import make_env_config
from safediff_core.policies import OraclePlanner, run_episode
from safediff_core.sim.doors import get_door
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
from safediff_core.task.regime import Regime


def _reset(shift: float) -> DoorOpeningEnv:
    env = DoorOpeningEnv(EnvConfig(camera=None, grasp_shift_m=shift))
    env.reset(seed=3, options={"door_id": MID_DOOR})
    return env


def _handle_centre(env: DoorOpeningEnv) -> np.ndarray:
    handles = env.handles
    state = p.getLinkState(handles.door, 1, computeForwardKinematics=1, physicsClientId=handles.client)
    return np.asarray(state[4])


@pytest.mark.parametrize("shift", [-0.04, 0.04])
def test_the_shift_moves_the_grasp_along_the_panel_and_the_radius_with_it(shift):
    """The tool holds the door ``shift`` from the handle's centre along the panel: the arc's radius
    grows by the shift (less the stand-off's share), the hinge and the tool's start stay a circle's
    centre and a point on it, and the grasp holds."""
    centre, shifted = _reset(0.0), _reset(shift)
    try:
        spec, scale = get_door(MID_DOOR), shifted.params.scale
        expected = float(np.linalg.norm(spec.grasp_point(scale, shift)[:2]))
        assert shifted.arc.radius == pytest.approx(expected, abs=1e-6)
        assert shifted.arc.radius - centre.arc.radius == pytest.approx(shift, abs=2e-3)
        assert shifted._grasp_error() < 1e-6
        # the handle's centre (the handle link's origin) is ``shift`` from the tool along the panel
        handle = _handle_centre(shifted)
        tool = shifted.arc.position(0.0)
        assert np.linalg.norm((handle - tool)[:2]) == pytest.approx(abs(shift), abs=1e-6)
    finally:
        centre.close()
        shifted.close()


def test_the_oracle_opens_a_door_held_off_its_handles_centre_softly():
    env = DoorOpeningEnv(EnvConfig(camera=None, grasp_shift_m=0.04))
    try:
        trace = run_episode(env, OraclePlanner(), seed=1, door_id=MID_DOOR).trace
    finally:
        env.close()
    assert trace["door_angle_deg"].max() >= 40.0 and trace["harmful_force"].max() < 5.0


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: EnvConfig(grasp_shift_m=0.2), "EnvConfig.grasp_shift_m"),
        (lambda: EnvConfig(grasp_shift_m=float("nan")), "EnvConfig.grasp_shift_m"),
        (lambda: EvalConfig("oracle", "test_unseen", 4, regime=Regime(grasp_shift_m=-0.07)), "--grasp-shift"),
    ],
)
def test_a_shift_off_the_handle_is_one_line_naming_the_field(build, field):
    with pytest.raises(ConfigError, match=field) as error:
        build()
    assert "\n" not in str(error.value)


def test_an_evaluation_carries_the_shift_and_records_it_only_when_set():
    calm = EvalConfig("oracle", "test_unseen", 4)
    assert "grasp_shift_m" not in calm.record()
    assert make_env_config(calm).grasp_shift_m == 0.0
    shifted = EvalConfig("oracle", "test_unseen", 4, regime=Regime(grasp_shift_m=0.04))
    assert shifted.record()["grasp_shift_m"] == 0.04
    assert make_env_config(shifted).grasp_shift_m == 0.04

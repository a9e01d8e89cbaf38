"""The door-opening environment: a KUKA iiwa14 holding a door handle, in PyBullet.

Physics facts this file relies on (measured with PyBullet 3.2.7; ``docs/design.md`` gives the numbers):

* physics and impedance control run at 500 Hz: at 240 Hz the point-to-point grasp is unstable with
  any useful orientation damping;
* the grasp is a ``JOINT_POINT2POINT`` constraint created at the tool point the arm actually reached
  (IK refined by Newton steps first), so the first step does not spike;
* ``getConstraintState`` gives the force on the handle in world axes (N);
* hinge friction is a velocity motor with target 0 whose max force is the friction torque (true
  Coulomb friction with stiction); hinge stiffness is a ``TORQUE_CONTROL`` term ``-k q`` each step;
* the default joint motors of the arm are disabled so that our torques are the only actuation.

Arm and door do not collide (all contact passes through the grasp), so the constraint force is the
whole interaction force, and harmful force = |F - (F . t) t| with ``t`` the arc tangent at the
door's actual angle.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pybullet as p
import pybullet_data

from safediff_core.errors import ConfigError
from safediff_core.sim.arc import DoorArc, decompose_force
from safediff_core.sim.disturbance import DisturbanceConfig, Push, PushSchedule
from safediff_core.sim.doors import (
    SEEN_DOOR_IDS,
    DoorSpec,
    check_grasp_shift,
    default_cache_dir,
    get_door,
    write_texture,
    write_urdf,
)
from safediff_core.sim.force_sensor import ForceSensor, ForceSensorConfig
from safediff_core.sim.grasp import GRASP_SPRING
from safediff_core.sim.impedance import ImpedanceController, ImpedanceGains
from safediff_core.sim.randomization import EpisodeParams, RandomizationConfig, draw_episode_params
from safediff_core.sim.robot_model import ROBOT_MESHES, robot_urdf
from safediff_core.sim.stiffness import GRASP_STIFFNESS, check_arm_stiffness
from safediff_core.sim.transforms import (
    canonical_hemisphere,
    orientation_error,
    quat_from_axis_angle,
    quat_multiply,
    quat_slerp,
    quat_to_matrix,
)
from safediff_core.utils.fingerprint import added_field

ARM_JOINTS = tuple(range(7))
EE_LINK = 6
FLANGE_IN_LINK = 0.045
"""Distance (m) from the link-7 frame to the iiwa's flange, along the link's z axis."""
LINK7_COM_IN_LINK = 0.02
"""Link 7's centre of mass along its z axis (its inertial frame is not rotated). Constraint frames are
given relative to the centre of mass, but ``calculateJacobian`` takes the point relative to the
*link frame* origin (bullet3 issue #4668; we checked it against finite differences), so the two
must not be mixed up: a 2 cm mix-up here showed up as ~1 N of spurious harmful force."""
STATE_DIM = 27
"""EE pose 7 + EE velocity 6 + joint positions 7 + joint velocities 7."""
WORKSPACE_LOW = np.array([-1.0, -1.0, -0.65])
WORKSPACE_HIGH = np.array([1.0, 1.0, 1.35])
"""A box (m, world) around every tool position the arm can reach: the iiwa's 0.82 m from its shoulder
(0.36 m above the base) plus the flange and the 0.1 m tool."""
GRASP_ORIENTATION = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), math.pi / 2)
"""Tool orientation at the closed door: the tool's z axis points into the door (world +x)."""
GRASP_ANGULAR_OFFSET_RAD = math.radians(10.0)
"""The paper's fixed angular offset between EE and handle frames: a roll about the tool axis."""


@dataclass(frozen=True)
class SimHandles:
    """PyBullet ids of one environment's scene (read-only use: stepping or editing it breaks the episode)."""

    client: int
    robot: int
    door: int | None
    grasp: int | None


@dataclass(frozen=True)
class CameraConfig:
    """Fixed camera looking at door and robot, rendered with PyBullet's CPU tiny renderer."""

    width: int = 64
    height: int = 64
    eye: tuple[float, float, float] = (0.1, -1.2, 1.1)
    target: tuple[float, float, float] = (0.65, 0.0, 0.55)
    fov_deg: float = 65.0
    light_direction: tuple[float, float, float] = (-1.0, -0.6, 2.0)
    light_colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """RGB colour of the light: a warm or cold cast shifts every pixel of the scene (a domain shift)."""
    robot_meshes: str = added_field("decimated")
    """How the robot is drawn (``sim.robot_model.ROBOT_MESHES``): a fifth of its triangles, at a fraction
    of the frame's cost, or pybullet_data's full meshes (the images of ``FRAMES_VERSION`` 1)."""

    def __post_init__(self) -> None:
        if not all(0.0 <= c <= 1.0 for c in self.light_colour):
            raise ConfigError(f"CameraConfig.light_colour must lie in [0, 1], got {self.light_colour}")
        if self.width < 8 or self.height < 8:
            raise ConfigError(f"CameraConfig width/height must be >= 8, got {self.width}x{self.height}")
        if self.robot_meshes not in ROBOT_MESHES:
            raise ConfigError(f"CameraConfig.robot_meshes must be one of {ROBOT_MESHES}, got {self.robot_meshes!r}")


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the environment; one frozen value per experiment."""

    physics_hz: int = 500
    """Physics and impedance-control rate."""
    control_hz: int = 10
    """Policy rate: one ``step`` call per control tick."""
    max_duration_s: float = 4.5
    """Time limit of an episode (truncation)."""
    goal_angle_deg: float = 40.0
    """The episode ends (terminated) once the door reaches this angle."""
    force_history: int = 8
    """Number of past control-tick force readings in the observation (newest last)."""
    camera: CameraConfig | None = field(default_factory=CameraConfig)
    """``None`` disables rendering (the non-learned planners do not need images)."""
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    door_ids: tuple[int, ...] = SEEN_DOOR_IDS
    """Doors drawn from when ``reset`` is not told which door to use."""
    disturbance: DisturbanceConfig | None = None
    """Periodic disturbance (:mod:`safediff_core.sim.disturbance`: the commanded target's jump, or a push
    on the door or the tool in the physics), off by default."""
    arc_centre: tuple[float, float, float] = (0.74, 0.0, 0.50)
    """Where the middle of the nominal opening arc is placed (robot base frame, m)."""
    door_yaw_deg: float = 0.0
    """Turns the door about z, away from its hinge side (0 = the door faces the robot squarely)."""
    tool_offset_m: float = 0.10
    """Tool point beyond the iiwa flange: the point that holds the handle."""
    rot_stiffness: float = 50.0
    """Rotational impedance stiffness Ko, N m/rad."""
    rot_damping: float = 0.1
    """Rotational damping Do, N m s/rad. 0.3 chatters at 500 Hz: the spin inertia of link 7 about the
    tool axis is only 6e-4 kg m^2, so Do * dt / I must stay well below 1."""
    max_force_n: float = 1000.0
    """A handle force above this ends the episode as a physics failure."""
    max_grasp_error_m: float = 0.02
    """A tool-to-handle distance above this ends the episode as a physics failure (the grasp slipped)."""
    grasp_stiffness: float | None = GRASP_STIFFNESS
    """Stiffness of the compliant grasp (N/m, :mod:`safediff_core.sim.grasp`): a gripper's fingers and
    pads give about 1 mm per 20 N. ``None``: a rigid point constraint that keeps the tool exactly on the
    handle, under which the force history says nothing the robot state does not (the grasp probe of
    ``safediff_core.studies.diagnosis``)."""
    grasp_damping: float = 50.0
    """Damping of the compliant grasp (N s/m)."""
    grasp_shift_m: float = 0.0
    """Where along the panel the fingers hold the handle, from its centre (m, + away from the hinge,
    at most ``sim.doors.MAX_GRASP_SHIFT_M``): the handle's arc radius grows by about this much. A
    gripper that closes a few centimetres off the handle's centre is invisible to the camera (its
    fingers cover the handle, and a pixel spans about 3 cm at the door), so the radius the door's
    look implies is off by the shift while the tool moves on the true arc. 0: the handle's centre."""
    handle_ft_sensor: bool = False
    """Enable the force/torque sensor on the handle's fixed joint (a cross-check; costs time)."""
    force_sensor: ForceSensorConfig | None = None
    """Errors of the force the planner observes (noise, bias, drift, latency); ``None``: the exact force.
    ``info`` and every metric always use the true force."""

    def with_arm_stiffness(self, stiffness: float | None) -> EnvConfig:
        """This environment with its arm's impedance stiffness drawn around ``stiffness`` (N/m, the
        paper's spread kept; :mod:`safediff_core.sim.stiffness`); ``None``: this one, unchanged."""
        if stiffness is None:
            return self
        check_arm_stiffness(stiffness, "arm_stiffness")
        spread = self.randomization.ee_stiffness[1]
        return dataclasses.replace(
            self, randomization=dataclasses.replace(self.randomization, ee_stiffness=(float(stiffness), spread))
        )

    def __post_init__(self) -> None:
        if self.physics_hz % self.control_hz:
            raise ConfigError(
                f"EnvConfig.physics_hz ({self.physics_hz}) must be a multiple of control_hz ({self.control_hz})"
            )
        if not 0 < self.goal_angle_deg < 90:
            raise ConfigError(f"EnvConfig.goal_angle_deg must lie in (0, 90), got {self.goal_angle_deg}")
        if self.force_history < 1:
            raise ConfigError(f"EnvConfig.force_history must be >= 1, got {self.force_history}")
        check_grasp_shift(self.grasp_shift_m, "EnvConfig.grasp_shift_m")
        if self.grasp_stiffness is not None and (self.grasp_stiffness <= 0 or self.grasp_damping < 0):
            raise ConfigError(
                f"EnvConfig.grasp_stiffness must be > 0 and grasp_damping >= 0, got {self.grasp_stiffness}, "
                f"{self.grasp_damping}"
            )
        for door_id in self.door_ids:
            get_door(door_id)

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return self.physics_hz // self.control_hz

    @property
    def max_ticks(self) -> int:
        """Control ticks before truncation."""
        return int(round(self.max_duration_s * self.control_hz))

    @property
    def goal_angle(self) -> float:
        return math.radians(self.goal_angle_deg)

    @property
    def tool_in_link(self) -> np.ndarray:
        """The tool point in link 7's frame (what ``calculateJacobian`` expects)."""
        return np.array([0.0, 0.0, FLANGE_IN_LINK + self.tool_offset_m])

    @property
    def tool_in_com(self) -> np.ndarray:
        """The tool point relative to link 7's centre of mass (what constraints expect)."""
        return self.tool_in_link - np.array([0.0, 0.0, LINK7_COM_IN_LINK])


@dataclass(frozen=True)
class RewardConfig:
    """The reward of one tick (the formula is :class:`DoorOpeningEnv`'s): progress paid only when safe,
    minus a weight on the tick's peak harmful force.

    Why these defaults: ``max_harmful_n`` is the success rule's force limit (``task.metrics``; a test
    keeps the two equal), so the reward and the paper's success agree on what is unsafe. ``harmful_weight``
    makes a tick at that limit (20 N x 0.001 = 0.02 rad) cost more than the opening a tick earns at the
    demonstrator's speed (0.12 m/s x 0.1 s on a handle radius of 0.6-1 m: 0.012-0.02 rad), so no speed
    of opening pays for pushing the force to the limit, while the ~1 N of a careful opening costs a few
    percent of its progress."""

    max_harmful_n: float = 20.0
    """Above this peak harmful force a tick's progress is not paid (N)."""
    harmful_weight: float = 0.001
    """Reward lost per newton of the tick's peak harmful force (rad / N)."""

    def __post_init__(self) -> None:
        if not self.max_harmful_n > 0 or not self.harmful_weight >= 0:
            raise ConfigError(
                f"RewardConfig needs max_harmful_n > 0 and harmful_weight >= 0, got {self.max_harmful_n}, "
                f"{self.harmful_weight}"
            )

    def reward(self, progress_rad: float, harmful_peak_n: float, failure: str | None) -> float:
        """One tick's reward from the door's progress, the tick's peak harmful force and its failure."""
        if failure is not None:
            return -self.harmful_weight * self.max_harmful_n
        paid = progress_rad if harmful_peak_n <= self.max_harmful_n else 0.0
        return float(paid - self.harmful_weight * harmful_peak_n)


QUAT_MIN_NORM = 1e-3
"""The shortest action quaternion :func:`checked_action` accepts; the step normalises any longer one
(a planner's orientation drifts off unit length, and an RL policy's raw action has any length), while a
quaternion this close to zero has no direction to normalise to and is refused."""


def checked_action(action) -> np.ndarray:
    """``action`` as a float64 pose (7,), or one :class:`ConfigError` naming what is wrong with it: its
    shape, its non-finite entries, or a quaternion shorter than :data:`QUAT_MIN_NORM`."""
    action = np.asarray(action, dtype=float)
    if action.shape != (7,):
        raise ConfigError(f"action must be a 7-D pose (position 3 + quaternion xyzw 4), got shape {action.shape}")
    bad = np.flatnonzero(~np.isfinite(action))
    if bad.size:
        values = ", ".join(f"[{i}] = {action[i]}" for i in bad)
        raise ConfigError(f"action has non-finite values ({values}): a pose must be finite")
    norm = float(np.linalg.norm(action[3:]))
    if norm < QUAT_MIN_NORM:
        raise ConfigError(
            f"action's quaternion {action[3:].tolist()} has norm {norm:.3g}: an orientation needs a quaternion "
            f"of norm >= {QUAT_MIN_NORM:g}, which the step normalises"
        )
    return action


class DoorOpeningEnv(gym.Env):
    """Pull a door open with an impedance-controlled iiwa14 that already holds the handle.

    ``step(action)`` takes the **target tool pose** for the end of the next 0.1 s tick, interpolated
    at 500 Hz; a planner therefore hands over one planned state per call.

    | action (7,)  | tool position (3, m, world) + quaternion (4, x y z w)          |
    |--------------|-----------------------------------------------------------------|
    | observation  |                                                                 |
    | ``state``    | (27,) float32: tool pose 7, tool twist 6 (m/s, rad/s), q 7, qd 7 |
    | ``force``    | (3,) float32: measured force on the handle, world frame, N       |
    | ``force_history`` | (K, 3) float32: the last K measured tick forces, oldest first |
    | ``image``    | (H, W, 3) uint8, only when a camera is configured               |

    The action space is float32 (what RL libraries expect); the arithmetic inside is float64, and a
    planner's float64 pose is used as it is. The quaternion is normalised; one shorter than
    :data:`QUAT_MIN_NORM` (no direction) is refused, like a non-finite or misshapen action
    (:func:`checked_action`: one line naming the values). The observation holds only what a robot measures: the
    true hinge angle is privileged and reaches the oracle and the demonstrator through
    :meth:`privileged_door_angle` (``policies.PlannerContext.of``), as the true arc does. The measured
    force is the true one unless ``config.force_sensor`` adds sensor errors. The paper's metrics are
    computed from the ``info`` dict (``harmful_force``, ``harmful_force_peak``, ``effective_force``,
    ``door_angle_deg``), which always holds the true force.

    ``reward`` (:class:`RewardConfig`) pays the door's opening only when it was safe:

        r = [no failure and F_peak <= F_max] * (theta_after - theta_before) - w * F_peak

    with ``F_peak`` the tick's peak harmful force (``info["harmful_force_peak"]``, the 500 Hz maximum;
    ``F_max`` on the tick that failed, whose measured peak may be unbounded), ``F_max`` the success
    rule's limit and ``w`` the weight on harmful force. A yank that opens the door past the limit earns
    nothing for its progress and pays for its force. No planner's closed loop reads the reward.

    ``terminated`` once the door reaches the goal angle or physics fails (``info["failure"]``),
    ``truncated`` at the time limit.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        config: EnvConfig | None = None,
        cache_dir: Path | None = None,
        render_mode: str | None = None,
        reward: RewardConfig | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        """Gymnasium's render mode: ``render()`` returns the camera's RGB array whatever it says."""
        self.config = config if config is not None else EnvConfig()
        self.reward_config = reward if reward is not None else RewardConfig()
        """How ``step`` rewards a tick; not part of :class:`EnvConfig`, since no planner, dataset or
        metric depends on it."""
        self._cache_dir = cache_dir
        self._client = p.connect(p.DIRECT)
        self._tool_in_com = self.config.tool_in_com
        self._tool_in_link = self.config.tool_in_link
        self._tool_in_link_list = self._tool_in_link.tolist()
        self._zeros7 = [0.0] * 7
        self._textures: dict[int, int] = {}
        self._sensor = ForceSensor(self.config.force_sensor) if self.config.force_sensor is not None else None
        self._door: int | None = None
        self._grasp: int | None = None
        self.params: EpisodeParams | None = None
        self.arc: DoorArc | None = None
        self._setup_world()
        self.action_space, self.observation_space = self._spaces()

    def _spaces(self) -> tuple[gym.spaces.Box, gym.spaces.Dict]:
        """Action and observation spaces, bounded where a physical limit exists: the arm's workspace
        (:data:`WORKSPACE_LOW` / :data:`WORKSPACE_HIGH`), unit quaternions, the hinge angle. Twist, joint
        angles and speeds and the force have none the simulator enforces (torque control lets joints pass
        the URDF's speed limits and, slightly, its position limits; the episode fails above
        ``max_force_n`` and reports the reading that did), so those stay unbounded."""
        unit = np.ones(4)
        pose_low = np.concatenate([WORKSPACE_LOW, -unit])
        pose_high = np.concatenate([WORKSPACE_HIGH, unit])
        free = np.full(STATE_DIM - 7, np.inf)  # twist 6, q 7, qd 7
        state_low = np.concatenate([pose_low, -free]).astype(np.float32)
        state_high = np.concatenate([pose_high, free]).astype(np.float32)
        k = self.config.force_history
        spaces = {
            "state": gym.spaces.Box(state_low, state_high, dtype=np.float32),
            "force": gym.spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float32),
            "force_history": gym.spaces.Box(-np.inf, np.inf, shape=(k, 3), dtype=np.float32),
        }
        if self.config.camera is not None:
            cam = self.config.camera
            spaces["image"] = gym.spaces.Box(0, 255, shape=(cam.height, cam.width, 3), dtype=np.uint8)
        action = gym.spaces.Box(pose_low.astype(np.float32), pose_high.astype(np.float32), dtype=np.float32)
        return action, gym.spaces.Dict(spaces)

    @property
    def tick(self) -> int:
        """Control ticks (0.1 s each) since the last reset."""
        return self._tick

    def tool_pose(self) -> np.ndarray:
        """The tool's pose now (7,: position, m, and quaternion x y z w), as the ``state`` observation
        begins: what a relative action (``sim.wrappers.PoseDeltaActions``) steps from."""
        return self._robot_state()[:7].astype(np.float64)

    def privileged_door_angle(self) -> float:
        """The true hinge angle now (rad), privileged: what the oracle plans from and the demonstrator
        records. Rounded to float32, as the observation once carried it, so that the oracle's plans and
        every dataset stay bit-identical."""
        return float(np.float32(self._door_angle))

    def privileged_tool_push(self, t: float, begun_by: float = math.inf) -> np.ndarray:
        """The external force (world, N) a tool push of the episode's disturbance applies at time ``t``
        if that push had begun by ``begun_by`` (:meth:`~safediff_core.sim.disturbance.PushSchedule.tool_push`),
        privileged: the demonstrator compensates the push it applies."""
        return self._pushes.tool_push(t, begun_by)

    @property
    def true_force(self) -> np.ndarray:
        """The true force on the handle after the last tick (world frame, N), before any sensor model."""
        return self._force.copy()

    @property
    def door_spec(self) -> DoorSpec:
        """The door of the current episode."""
        return self._spec

    @property
    def handles(self) -> SimHandles:
        """The PyBullet client and body ids, for tools that read the scene (the meshcat recorder, the bench)."""
        return SimHandles(self._client, self._robot, self._door, self._grasp)

    # ------------------------------------------------------------------ world setup
    def _setup_world(self) -> None:
        c = self._client
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(1.0 / self.config.physics_hz, physicsClientId=c)
        meshes = self.config.camera.robot_meshes if self.config.camera is not None else "full"
        cache_dir = self._cache_dir if self._cache_dir is not None else default_cache_dir()
        self._robot = p.loadURDF(robot_urdf(meshes, cache_dir), useFixedBase=True, physicsClientId=c)
        p.setJointMotorControlArray(self._robot, ARM_JOINTS, p.VELOCITY_CONTROL, forces=self._zeros7, physicsClientId=c)
        limits = [p.getJointInfo(self._robot, j, physicsClientId=c)[8:10] for j in ARM_JOINTS]
        self._q_lower = np.array([lo for lo, _ in limits])
        self._q_upper = np.array([hi for _, hi in limits])
        floor = p.createVisualShape(
            p.GEOM_BOX, halfExtents=[1.5, 1.5, 0.005], rgbaColor=[0.55, 0.57, 0.6, 1], physicsClientId=c
        )
        p.createMultiBody(baseMass=0, baseVisualShapeIndex=floor, basePosition=[0.4, 0, -0.005], physicsClientId=c)
        if self.config.camera is not None:
            cam = self.config.camera
            self._view = p.computeViewMatrix(cam.eye, cam.target, [0, 0, 1], physicsClientId=c)
            self._proj = p.computeProjectionMatrixFOV(cam.fov_deg, cam.width / cam.height, 0.05, 5.0, physicsClientId=c)

    def close(self) -> None:
        """Release the PyBullet client; safe to call twice."""
        if self._client >= 0:
            with contextlib.suppress(p.error):
                p.disconnect(physicsClientId=self._client)
            self._client = -1

    # ------------------------------------------------------------------ episode setup
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode with the robot holding the handle of a closed door.

        ``options`` may hold ``door_id`` (else drawn uniformly from ``config.door_ids``) and
        ``params`` (an :class:`EpisodeParams` to replay instead of drawing).
        """
        super().reset(seed=seed)
        options = options or {}
        params: EpisodeParams | None = options.get("params")
        if params is None:
            door_id = options.get("door_id")
            if door_id is None:
                door_id = int(self.np_random.choice(self.config.door_ids))
            get_door(door_id)
            params = draw_episode_params(self.np_random, door_id, self.config.randomization, self.config.max_duration_s)
        self.params = params
        gains = ImpedanceGains(
            stiffness=params.ee_stiffness,
            damping=params.ee_damping,
            rot_stiffness=self.config.rot_stiffness,
            rot_damping=self.config.rot_damping,
        )
        self._load_door(params)
        self._place_robot_at_handle()
        self._controller = ImpedanceController(gains, self._q_rest, float(self._tool_in_link[2]))
        self._pushes = PushSchedule.draw(
            self.config.disturbance, self.np_random, self.config.max_duration_s, self.config.physics_hz
        )
        self._sample_flags = (False, False)  # (disturbed, peak-exempt) of the latest sample
        self._tick = 0
        self._time = 0.0
        self._failure: str | None = None
        self._door_speed = 0.0
        self._spring_args = self._grasp_spring_args()
        self._force = self._read_force()
        self._measured = self._force
        if self._sensor is not None:  # drawn last, so the episode's other draws never depend on it
            self._measured = self._sensor.reset(int(self.np_random.integers(2**31 - 1)), self._force)
        self._force_history = np.zeros((self.config.force_history, 3), dtype=np.float32)
        self._door_angle = 0.0
        self._target = self.arc.pose(0.0)
        return self._get_obs(), self._get_info(harmful_peak=0.0)

    def _load_door(self, params: EpisodeParams) -> None:
        c = self._client
        spec = get_door(params.door_id)
        if self._grasp is not None:
            p.removeConstraint(self._grasp, physicsClientId=c)
            self._grasp = None
        if self._door is not None:
            p.removeBody(self._door, physicsClientId=c)
        goal = self.config.goal_angle
        grasp_local = spec.grasp_point(params.scale, self.config.grasp_shift_m)
        radius = float(np.linalg.norm(grasp_local[:2]))
        yaw = -spec.side_sign * math.radians(self.config.door_yaw_deg)
        door_quat = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), yaw)
        door_rot = quat_to_matrix(door_quat)
        # Place the closed-door grasp point so that the nominal arc is centred on ``arc_centre``:
        # in the door frame the handle moves along -x and towards the hinge while opening.
        half_travel = np.array(
            [0.5 * radius * math.sin(goal), spec.side_sign * 0.5 * radius * (1 - math.cos(goal)), 0.0]
        )
        start = np.asarray(self.config.arc_centre) + door_rot @ half_travel + np.asarray(params.position_offset)
        base = start - door_rot @ grasp_local
        self._door = p.loadURDF(
            str(write_urdf(spec, self._cache_dir)),
            basePosition=base.tolist(),
            baseOrientation=door_quat.tolist(),
            useFixedBase=True,
            globalScaling=params.scale,
            physicsClientId=c,
        )
        for link in (-1, 0, 1):
            for robot_link in range(-1, 7):
                p.setCollisionFilterPair(self._robot, self._door, robot_link, link, 0, physicsClientId=c)
        p.resetJointState(self._door, 0, 0.0, 0.0, physicsClientId=c)
        # Coulomb friction with stiction: a velocity motor holding zero speed with limited torque.
        p.setJointMotorControl2(
            self._door, 0, p.VELOCITY_CONTROL, targetVelocity=0.0, force=params.hinge_friction, physicsClientId=c
        )
        p.setJointMotorControl2(self._door, 1, p.VELOCITY_CONTROL, force=0.0, physicsClientId=c)
        if self.config.camera is not None:
            if spec.door_id not in self._textures:
                self._textures[spec.door_id] = p.loadTexture(
                    str(write_texture(spec, self._cache_dir)), physicsClientId=c
                )
            p.changeVisualShape(self._door, 0, textureUniqueId=self._textures[spec.door_id], physicsClientId=c)
        if self.config.handle_ft_sensor:
            p.enableJointForceTorqueSensor(self._door, 1, True, physicsClientId=c)
        self._grasp_start = start
        self._door_quat = door_quat
        self._spec = spec
        hinge = base + np.array([0.0, 0.0, grasp_local[2]])
        self._hinge = hinge

    def _tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        state = p.getLinkState(self._robot, EE_LINK, computeForwardKinematics=1, physicsClientId=self._client)
        quat = np.asarray(state[5])
        return np.asarray(state[4]) + quat_to_matrix(quat) @ self._tool_in_link, quat

    def _set_arm_q(self, q: np.ndarray) -> None:
        for j in ARM_JOINTS:
            p.resetJointState(self._robot, j, float(q[j]), 0.0, physicsClientId=self._client)

    def _place_robot_at_handle(self) -> None:
        """Put the tool exactly on the handle (IK, then Newton steps), then attach the grasp."""
        c = self._client
        target_quat = self._grasp_orientation()
        rot = quat_to_matrix(target_quat)
        link_target = self._grasp_start - rot @ np.array([0.0, 0.0, FLANGE_IN_LINK + self.config.tool_offset_m])
        rest = [0.0, 0.7, 0.0, -1.4, 0.0, 0.9, 0.0]
        self._set_arm_q(np.array(rest))
        q = np.array(
            p.calculateInverseKinematics(
                self._robot,
                EE_LINK,
                link_target.tolist(),
                target_quat.tolist(),
                lowerLimits=self._q_lower.tolist(),
                upperLimits=self._q_upper.tolist(),
                jointRanges=(self._q_upper - self._q_lower).tolist(),
                restPoses=rest,
                maxNumIterations=200,
                residualThreshold=1e-6,
                physicsClientId=c,
            )
        )
        margin = 0.02
        for _ in range(60):
            q = np.clip(q, self._q_lower + margin, self._q_upper - margin)
            self._set_arm_q(q)
            pos, quat = self._tool_pose()
            err = np.concatenate([self._grasp_start - pos, orientation_error(target_quat, quat)])
            if np.linalg.norm(err) < 1e-7:
                break
            jac = self._jacobian(q)
            q = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-8 * np.eye(6), err)
        self._q_rest = q.copy()
        pos, quat = self._tool_pose()
        # Attach at the tool point actually reached, expressed in the handle's COM frame.
        handle = p.getLinkState(self._door, 1, computeForwardKinematics=1, physicsClientId=c)
        inv_pos, inv_quat = p.invertTransform(handle[0], handle[1])
        child_local, _ = p.multiplyTransforms(inv_pos, inv_quat, pos.tolist(), [0, 0, 0, 1])
        if self.config.grasp_stiffness is None:
            self._grasp = p.createConstraint(
                self._robot,
                EE_LINK,
                self._door,
                1,
                p.JOINT_POINT2POINT,
                [0, 0, 0],
                self._tool_in_com.tolist(),
                list(child_local),
                physicsClientId=c,
            )
            p.changeConstraint(self._grasp, maxForce=1e6, physicsClientId=c)
        self._handle_local = np.asarray(child_local)
        spec = self._spec
        self.arc = DoorArc(
            hinge=self._hinge.copy(),
            axis_sign=spec.side_sign,
            grasp_offset=pos - self._hinge,
            orientation0=quat,
        )
        self._quat_ref = quat

    def _grasp_spring_args(self) -> tuple | None:
        """The episode's constant arguments of :func:`~safediff_core.sim.grasp.grasp_spring` (tool offset
        first, then the arc and the gains), or ``None`` for the rigid grasp."""
        k = self.config.grasp_stiffness
        if k is None:
            return None
        arc = self.arc
        return (
            float(self._tool_in_link[2]),
            tuple(float(v) for v in arc.hinge),
            tuple(float(v) for v in arc.grasp_offset),
            float(arc.axis_sign),
            float(k),
            float(self.config.grasp_damping),
        )

    def _grasp_orientation(self) -> np.ndarray:
        roll = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), GRASP_ANGULAR_OFFSET_RAD)
        return quat_multiply(self._door_quat, quat_multiply(GRASP_ORIENTATION, roll))

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        lin, ang = p.calculateJacobian(
            self._robot,
            EE_LINK,
            self._tool_in_link_list,
            q.tolist(),
            self._zeros7,
            self._zeros7,
            physicsClientId=self._client,
        )
        return np.vstack([np.asarray(lin), np.asarray(ang)])

    def _apply_push(self, push: Push, door_q: float, link) -> None:
        """Apply one substep's push in the physics: on the door leaf at the handle along the arc's
        tangent, or on the tool point."""
        c = self._client
        if self.config.disturbance.acts_on == "door":
            force = push.amplitude * push.direction[0] * self.arc.tangent(door_q)
            point = self.arc.position(door_q)
            p.applyExternalForce(self._door, 0, force.tolist(), point.tolist(), p.WORLD_FRAME, physicsClientId=c)
            return
        point = np.asarray(link[4]) + quat_to_matrix(np.asarray(link[5])) @ self._tool_in_link
        force = push.amplitude * push.direction
        p.applyExternalForce(self._robot, EE_LINK, force.tolist(), point.tolist(), p.WORLD_FRAME, physicsClientId=c)

    def _substep_targets(self, position: np.ndarray, quat: np.ndarray, dt: float) -> list[tuple[float, ...]]:
        """The tick's 500 Hz targets as float tuples: position interpolated linearly and orientation by
        slerp from the previous tick's target to the new one, each displaced by the disturbance
        impulse active at its step's end time. Computed for all substeps at once, outside the loop."""
        n = self.config.substeps
        fractions = np.arange(1, n + 1) / n
        start_pos, start_quat = self._target[:3], self._target[3:]
        positions = start_pos + fractions[:, None] * (position - start_pos)
        if self._pushes.displaces_target:
            for i, t in enumerate(self._pushes.substep_times(self._time, n, dt)):
                offset = self._pushes.target_offset(t)
                if offset is not None:
                    positions[i] += offset
        targets = np.concatenate([positions, quat_slerp(start_quat, quat, fractions)], axis=1)
        return [tuple(target) for target in targets.tolist()]

    # ------------------------------------------------------------------ stepping
    def step(self, action: np.ndarray):
        """Track ``action`` (target tool pose at the end of the tick) for one 0.1 s control tick."""
        if self._failure is not None or self.arc is None:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        action = checked_action(action)
        target_quat = action[3:] / np.linalg.norm(action[3:])
        c = self._client
        robot, door = self._robot, self._door
        controller = self._controller
        dt = 1.0 / self.config.physics_hz
        stiffness = float(self.params.hinge_stiffness)
        angle_before = self._door_angle
        harmful_peak = 0.0
        max_force_sq = self.config.max_force_n**2
        tangent_xy = self.arc.tangent_xy
        door_q, door_qd = self._door_angle, self._door_speed
        spring = self._spring_args
        tick_start = self._time
        pushes = self._pushes.physics_pushes(tick_start, self.config.substeps, dt)
        pushed = False
        for target, push in zip(self._substep_targets(action[:3], target_quat, dt), pushes, strict=True):
            states = p.getJointStates(robot, ARM_JOINTS, physicsClientId=c)
            q = tuple([s[0] for s in states])
            qd = tuple([s[1] for s in states])
            link = p.getLinkState(robot, EE_LINK, physicsClientId=c)
            lin, ang = p.calculateJacobian(
                robot, EE_LINK, self._tool_in_link_list, q, qd, self._zeros7, physicsClientId=c
            )
            bias = p.calculateInverseDynamics(robot, q, qd, self._zeros7, physicsClientId=c)
            tau = controller.torques(lin, ang, link[4], link[5], q, qd, target, tuple(bias))
            if tau is None:
                self._failure = "physics: non-finite torques"
                break
            p.setJointMotorControlArray(robot, ARM_JOINTS, p.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=c)
            p.setJointMotorControl2(door, 0, p.TORQUE_CONTROL, force=-stiffness * door_q, physicsClientId=c)
            if spring is not None:  # the compliant grasp: equal and opposite forces on handle and tool
                force, tool, handle = GRASP_SPRING(link[4], link[5], *spring[:1], lin, qd, *spring[1:], door_q, door_qd)
                p.applyExternalForce(door, 1, force, handle, p.WORLD_FRAME, physicsClientId=c)
                reaction = (-force[0], -force[1], -force[2])
                p.applyExternalForce(robot, EE_LINK, reaction, tool, p.WORLD_FRAME, physicsClientId=c)
            if push is not None:
                self._apply_push(push, door_q, link)
                pushed = True
            p.stepSimulation(physicsClientId=c)
            self._time += dt
            if spring is None:
                force = p.getConstraintState(self._grasp, physicsClientId=c)
            door_state = p.getJointState(door, 0, physicsClientId=c)
            door_q, door_qd = door_state[0], door_state[1]
            force_sq = force[0] * force[0] + force[1] * force[1] + force[2] * force[2]
            if not force_sq <= max_force_sq:  # also catches NaN
                self._failure = "physics: handle force above limit"
                break
            _, harmful = decompose_force(force, (*tangent_xy(door_q), 0.0))
            harmful_peak = max(harmful_peak, harmful)
        self._door_angle, self._door_speed = door_q, door_qd
        self._force = self._read_force()
        self._target = np.concatenate([action[:3], target_quat])
        self._tick += 1
        self._measured = self._force if self._sensor is None else self._sensor.measure(self._force, self._time)
        if self._failure is None and self._grasp_error() > self.config.max_grasp_error_m:
            self._failure = "physics: grasp constraint violated"
        self._force_history = np.roll(self._force_history, -1, axis=0)
        self._force_history[-1] = self._measured
        self._sample_flags = self._pushes.sample_flags(tick_start, self._time, pushed)
        obs = self._get_obs()
        info = self._get_info(harmful_peak=harmful_peak)
        reward = self.reward_config.reward(self._door_angle - angle_before, info["harmful_force_peak"], self._failure)
        terminated = self._failure is not None or self._door_angle >= self.config.goal_angle
        truncated = not terminated and self._tick >= self.config.max_ticks
        return obs, reward, terminated, truncated, info

    def _read_force(self) -> np.ndarray:
        """The force on the handle now (world, N): the point constraint's, or the compliant grasp's spring."""
        c = self._client
        if self._spring_args is None:
            return np.asarray(p.getConstraintState(self._grasp, physicsClientId=c), dtype=float)
        states = p.getJointStates(self._robot, ARM_JOINTS, physicsClientId=c)
        q, qd = tuple([s[0] for s in states]), tuple([s[1] for s in states])
        link = p.getLinkState(self._robot, EE_LINK, physicsClientId=c)
        lin, _ = p.calculateJacobian(
            self._robot, EE_LINK, self._tool_in_link_list, q, qd, self._zeros7, physicsClientId=c
        )
        door_q, door_qd = p.getJointState(self._door, 0, physicsClientId=c)[:2]
        spring = self._spring_args
        force, _, _ = GRASP_SPRING(link[4], link[5], *spring[:1], lin, qd, *spring[1:], door_q, door_qd)
        return np.asarray(force, dtype=float)

    def _grasp_error(self) -> float:
        tool, _ = self._tool_pose()
        handle = p.getLinkState(self._door, 1, computeForwardKinematics=1, physicsClientId=self._client)
        point = np.asarray(handle[0]) + quat_to_matrix(np.asarray(handle[1])) @ self._handle_local
        return float(np.linalg.norm(tool - point))

    def handle_sensor_force(self) -> np.ndarray:
        """Grasp force on the handle measured by the F/T sensor of its fixed joint (world frame, N).

        An independent measurement of what ``getConstraintState`` reports. The sensor gives the joint
        reaction in the handle's frame; the handle is held by the grasp, its mount and gravity, so
        ``F_grasp = -R @ reaction + m g z`` (quasi-static; we measured agreement within 0.02 N).
        Needs ``EnvConfig(handle_ft_sensor=True)``.
        """
        if not self.config.handle_ft_sensor:
            raise RuntimeError("handle_sensor_force() needs EnvConfig(handle_ft_sensor=True)")
        c = self._client
        reaction = np.asarray(p.getJointState(self._door, 1, physicsClientId=c)[2][:3])
        handle = p.getLinkState(self._door, 1, computeForwardKinematics=1, physicsClientId=c)
        weight = p.getDynamicsInfo(self._door, 1, physicsClientId=c)[0] * 9.81
        return -quat_to_matrix(np.asarray(handle[5])) @ reaction + np.array([0.0, 0.0, weight])

    # ------------------------------------------------------------------ observation
    def _robot_state(self) -> np.ndarray:
        c = self._client
        states = p.getJointStates(self._robot, ARM_JOINTS, physicsClientId=c)
        q = np.array([s[0] for s in states])
        qd = np.array([s[1] for s in states])
        pos, quat = self._tool_pose()
        twist = self._jacobian(q) @ qd
        quat = canonical_hemisphere(quat, self._quat_ref)
        return np.concatenate([pos, quat, twist, q, qd]).astype(np.float32)

    def render(self) -> np.ndarray:
        """RGB image (H, W, 3) of the fixed camera."""
        cam = self.config.camera
        if cam is None:
            raise RuntimeError("render() needs a camera: EnvConfig(camera=CameraConfig())")
        light = self.params.light if self.params is not None else 0.5
        _, _, rgba, _, _ = p.getCameraImage(
            cam.width,
            cam.height,
            self._view,
            self._proj,
            renderer=p.ER_TINY_RENDERER,
            lightDirection=cam.light_direction,
            lightColor=list(cam.light_colour),
            lightAmbientCoeff=light,
            lightDiffuseCoeff=0.6,
            lightSpecularCoeff=0.1,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self._client,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3]

    def _get_obs(self) -> dict[str, np.ndarray]:
        obs = {
            "state": self._robot_state(),
            "force": self._measured.astype(np.float32),
            "force_history": self._force_history.copy(),
        }
        if self.config.camera is not None:
            obs["image"] = self.render()
        return obs

    def _get_info(self, harmful_peak: float) -> dict[str, Any]:
        effective, harmful = decompose_force(self._force, self.arc.tangent(self._door_angle))
        return {
            "time": self._tick / self.config.control_hz,
            "tick": self._tick,
            "door_angle_deg": math.degrees(self._door_angle),
            "force": self._force.copy(),
            "effective_force": effective,
            "harmful_force": harmful,
            "harmful_force_peak": max(harmful_peak, harmful),
            "disturbed": self._sample_flags[0],
            "peak_exempt": self._sample_flags[1],
            "failure": self._failure,
            "target": self._target.copy(),
        }

"""The periodic disturbance of the paper's second question, in four kinds.

Every kind repeats at ``frequency_hz`` (the paper: 1.5 Hz), the first push one period after the start,
each with a direction drawn per push from the episode's seed. What differs is where it acts:

* ``tool_lean`` (a person leaning on the arm), **the default** (:data:`DEFAULT_KIND`): a sustained
  force of ``force_n`` on the tool for ``duration_s`` of every period, horizontal direction drawn per
  push, square in time with 20 ms ramps. Sized by its story, not by travel: 25 N is a firm push of a
  hand (a 2.5 kg weight), held for 0.3 s; the 3 cm of the paper would be a 90 N lean on a tool held at
  3000 N/m. Its first policy tick is felt before a 10 Hz planner can answer; the rest of it is what a
  planner that reads the force can relieve, and one that does not cannot.
* ``target`` (the paper's protocol as first built): for ``duration_s`` the **commanded target** jumps by
  ``magnitude_m`` (3 cm) in a direction drawn on the sphere. The impedance controller turns it into
  ~K x 3 cm = 90 N before any planner can act, so it measures the injection, not the planners; kept for
  comparison with the committed rows.
* ``door_push`` (a person or a draught pushing the door): a force on the door leaf at the handle, along
  the arc's tangent (opening or closing, drawn per push), a half-sine pulse of ``duration_s``. Its
  impulse is sized so the handle of a free door (no robot) at the catalogue's median hinge friction
  travels the paper's 3 cm (:func:`free_handle_travel`).
* ``tool_bump`` (a bump against the arm): the same pulse on the tool, in a horizontal direction drawn
  per push, sized so the free tool (the arm holding its target, no grasp) travels 3 cm
  (:func:`free_tool_travel`).

The pushes act in the physics: a planner sees them only through the next tick's robot state and force
readings. Nothing about a push is in the observation or the planner's context.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError

DISTURBANCE_KINDS = ("tool_lean", "target", "door_push", "tool_bump")
DEFAULT_KIND = "tool_lean"
"""What ``evaluate --disturbance`` and notebook 05 run: the one kind of the four that a planner can
answer and that separates a force-aware planner from a force-blind one
(``benchmarks/results/disturbance_kinds.md``; the physical reasons in ``docs/design.md``)."""
PULSES = ("half_sine", "square")
DIRECTIONS = ("sphere", "horizontal", "tangent")
RAMP_S = 0.02
"""Rise and fall of a square pulse (s): a hand does not apply its force in one physics step."""


@dataclass(frozen=True)
class DisturbanceConfig:
    """One kind of periodic disturbance (see the module docstring). The plain default is the default
    kind, the 25 N lean; build another kind's calibrated sizes with :func:`disturbance_of_kind`
    (``DisturbanceConfig(kind="target")`` alone would keep the lean's duration and direction)."""

    kind: str = DEFAULT_KIND
    frequency_hz: float = 1.5
    magnitude_m: float = 0.03
    """``target``: how far the commanded target jumps (m)."""
    duration_s: float = 0.3
    """How long each push acts: one policy tick for ``target``."""
    impulse_ns: float = 0.0
    """``door_push`` and ``tool_bump``: the impulse of each pulse (N s)."""
    force_n: float = 25.0
    """``tool_lean``: the force held during each push (N)."""
    pulse: str = "square"
    """``half_sine`` or ``square`` (with :data:`RAMP_S` ramps); ``target`` is a jump, whatever this says."""
    direction: str = "horizontal"
    """``sphere`` (``target``), ``horizontal`` (the tool pushes) or ``tangent`` (the door push, either sign)."""

    def __post_init__(self) -> None:
        checks = {
            "kind": (self.kind in DISTURBANCE_KINDS, f"one of {', '.join(DISTURBANCE_KINDS)}"),
            "pulse": (self.pulse in PULSES, f"one of {', '.join(PULSES)}"),
            "direction": (self.direction in DIRECTIONS, f"one of {', '.join(DIRECTIONS)}"),
            "frequency_hz": (_finite(self.frequency_hz) and self.frequency_hz > 0, "a finite number > 0"),
            "magnitude_m": (_finite(self.magnitude_m) and 0 <= self.magnitude_m <= 0.2, "in [0, 0.2] m"),
            "duration_s": (_finite(self.duration_s) and self.duration_s > 0, "a finite number > 0"),
            "impulse_ns": (_finite(self.impulse_ns) and 0 <= self.impulse_ns <= 50, "in [0, 50] N s"),
            "force_n": (_finite(self.force_n) and 0 <= self.force_n <= 200, "in [0, 200] N"),
        }
        for name, (ok, expected) in checks.items():
            if not ok:
                raise ConfigError(f"DisturbanceConfig.{name} must be {expected}, got {getattr(self, name)!r}")
        if self.duration_s >= 1.0 / self.frequency_hz:
            raise ConfigError(
                f"DisturbanceConfig.duration_s ({self.duration_s}) must be shorter than the period "
                f"({1.0 / self.frequency_hz:.3f} s)"
            )
        if self.kind == "door_push" and self.direction != "tangent":
            raise ConfigError("DisturbanceConfig.direction must be 'tangent' for a door push (it acts along the arc)")
        if self.kind != "door_push" and self.direction == "tangent":
            raise ConfigError(f"DisturbanceConfig.direction 'tangent' is the door push's, not {self.kind!r}'s")

    @property
    def acts_on(self) -> str:
        """``target``, ``door`` or ``tool``."""
        return {"target": "target", "door_push": "door"}.get(self.kind, "tool")

    def onsets(self, until_s: float) -> np.ndarray:
        """Start times (s) of the pushes up to ``until_s``: one per period, the first after one period."""
        period = 1.0 / self.frequency_hz
        return period * np.arange(1, int(until_s // period) + 1)

    def push_index(self, t: float) -> int | None:
        """Which push (0-based) acts at time ``t``, or None."""
        period = 1.0 / self.frequency_hz
        k = int(t // period)
        if k == 0 or t - k * period >= self.duration_s:
            return None
        return k - 1

    def amplitude(self, t: float) -> float:
        """The push's force at ``t`` (N; 0 outside a push): a half-sine of the impulse, or the lean's
        force with its ramps. Not used by ``target``."""
        period = 1.0 / self.frequency_hz
        k = int(t // period)
        u = t - k * period
        if k == 0 or u >= self.duration_s:
            return 0.0
        if self.kind == "tool_lean":
            ramp = min(1.0, u / RAMP_S, (self.duration_s - u) / RAMP_S)
            return self.force_n * max(0.0, ramp)
        if self.pulse == "half_sine":
            return self.impulse_ns * math.pi / (2.0 * self.duration_s) * math.sin(math.pi * u / self.duration_s)
        return self.impulse_ns / self.duration_s

    def draw_directions(self, rng: np.random.Generator, pushes: int) -> np.ndarray:
        """One direction per push, (pushes, 3): on the sphere, in the horizontal plane, or a sign (+-1 in
        the first column) along the arc's tangent."""
        if self.direction == "sphere":
            dirs = rng.normal(size=(pushes, 3))
            return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        if self.direction == "horizontal":
            phi = rng.uniform(0.0, 2.0 * math.pi, size=pushes)
            return np.stack([np.cos(phi), np.sin(phi), np.zeros(pushes)], axis=1)
        signs = rng.choice([-1.0, 1.0], size=pushes)
        return np.stack([signs, np.zeros(pushes), np.zeros(pushes)], axis=1)


def _finite(value) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


_IMPULSE = {"duration_s": 0.05, "pulse": "half_sine", "force_n": 0.0}
PUSH_DEFAULTS: dict[str, dict] = {
    "target": {"duration_s": 0.1, "direction": "sphere", "force_n": 0.0},
    "door_push": {**_IMPULSE, "direction": "tangent", "impulse_ns": 1.65},
    "tool_bump": {**_IMPULSE, "direction": "horizontal", "impulse_ns": 7.14},
    "tool_lean": {},
}
"""Each kind's sizes beside the plain defaults (the lean's). The impulses are the median over catalogue
doors of the impulse that moves the free body 3 cm (``benchmarks/results/push_calibration.md``: the
door push's spans 1.26-1.95 N s with the door's inertia; a test measures the 3 cm again); the lean is
sized by its story (module docstring)."""


SIZE_FIELDS = {"target": "magnitude_m", "door_push": "impulse_ns", "tool_bump": "impulse_ns", "tool_lean": "force_n"}
"""The field that sizes each kind (m, N s, N s, N): what a strength sweep changes."""


def disturbance_of_kind(kind: str, size: float | None = None, **overrides) -> DisturbanceConfig:
    """The calibrated disturbance of ``kind``, with ``overrides``; ``size`` sets its
    :data:`SIZE_FIELDS` field (a strength sweep), in that field's unit."""
    if kind not in PUSH_DEFAULTS:
        raise ConfigError(f"unknown disturbance kind {kind!r}: choose one of {', '.join(DISTURBANCE_KINDS)}")
    if size is not None:
        overrides = {**overrides, SIZE_FIELDS[kind]: size}
    return DisturbanceConfig(kind=kind, **{**PUSH_DEFAULTS[kind], **overrides})


@dataclass(frozen=True)
class Push:
    """One physics substep's push: its force (N) and the direction drawn for it (world; for the door
    push, a sign in the first column)."""

    amplitude: float
    direction: np.ndarray


class PushSchedule:
    """One episode's disturbance in time: which push acts at each physics substep, where the commanded
    target is displaced, what the demonstrator may know of a push, and which samples the success rule
    exempts. The environment asks it once per tick; the physics of applying a push stays there.

    The directions are drawn once per episode (one per period up to the time limit, plus one), from the
    episode's generator right after the door and arm are set up, so every method meets the same pushes.
    Every time here is the substep clock the environment accumulates (``t += dt``), never recomputed
    from a tick count, so the schedule and the physics agree to the last bit.
    """

    def __init__(self, config: DisturbanceConfig | None, directions: np.ndarray, physics_hz: float) -> None:
        self.config = config
        self.directions = directions
        self.physics_hz = physics_hz

    @classmethod
    def draw(
        cls, config: DisturbanceConfig | None, rng: np.random.Generator, max_duration_s: float, physics_hz: float
    ) -> PushSchedule:
        """The schedule of an episode of at most ``max_duration_s``; no disturbance draws nothing."""
        if config is None:
            return cls(None, np.zeros((0, 3)), physics_hz)
        pushes = int(math.ceil(max_duration_s * config.frequency_hz)) + 1
        return cls(config, config.draw_directions(rng, pushes), physics_hz)

    @staticmethod
    def substep_times(start: float, substeps: int, dt: float) -> list[float]:
        """The end times of a tick's substeps, accumulated as the physics loop accumulates its clock."""
        times, t = [], start
        for _ in range(substeps):
            t += dt
            times.append(t)
        return times

    @property
    def displaces_target(self) -> bool:
        """The commanded target jumps (``target``): the substep targets need :meth:`target_offset`."""
        return self.config is not None and self.config.kind == "target"

    def target_offset(self, t: float) -> np.ndarray | None:
        """The commanded target's jump at ``t`` (``target`` only), or None."""
        if not self.displaces_target:
            return None
        k = self.config.push_index(t)
        return None if k is None else self.config.magnitude_m * self.directions[k]

    def physics_pushes(self, start: float, substeps: int, dt: float) -> list[Push | None]:
        """Per substep of the tick that begins at ``start``, the push acting at its end time (on the door
        or the tool), or None."""
        if self.config is None or self.config.acts_on == "target":
            return [None] * substeps
        pushes: list[Push | None] = []
        for t in self.substep_times(start, substeps, dt):
            k = self.config.push_index(t)
            pushes.append(None if k is None else Push(self.config.amplitude(t), self.directions[k]))
        return pushes

    def tool_push(self, t: float, begun_by: float = math.inf) -> np.ndarray:
        """The external force (world, N) a tool push applies at ``t`` if that push had begun by
        ``begun_by`` (zero otherwise, outside a push, and for a door push or a setpoint jump):
        privileged, what only a demonstrator that reads the simulator can know."""
        if self.config is None or self.config.acts_on != "tool":
            return np.zeros(3)
        k = self.config.push_index(t)
        if k is None or k >= len(self.directions):  # none, or past the episode's time limit
            return np.zeros(3)
        if (k + 1) / self.config.frequency_hz > begun_by:
            return np.zeros(3)
        return self.config.amplitude(t) * self.directions[k]

    def onset_between(self, start: float, end: float) -> bool:
        """A push began in the tick (``start``, ``end``]: the tick whose sample is the first to have felt
        it, before a 10 Hz planner could answer. Both edges are moved back by half a physics step, so an
        onset that coincides with a tick's end (every third push at 1.5 Hz and 10 Hz, up to the clock's
        rounding) belongs to the next tick, the one in which the push acts, and every onset to exactly
        one tick."""
        if self.config is None or end <= start:
            return False
        period, edge = 1.0 / self.config.frequency_hz, 0.5 / self.physics_hz
        first = max(1, math.floor((start - edge) / period) + 1)
        return first * period <= end - edge

    def sample_flags(self, start: float, end: float, pushed: bool) -> tuple[bool, bool]:
        """For the sample at the end of the tick (``start``, ``end``] in which a push acted if ``pushed``:
        whether it is disturbed, and whether the paper's reading exempts it from the peak-force test.

        Disturbed: the target is displaced now (``target``), or a push acted during the tick (the
        physics pushes, which may end before the tick does). Exempt: a displaced target, as before the
        pushes, or the end of the tick in which a push began, before a 10 Hz planner could answer it."""
        if self.config is None:
            return False, False
        if self.config.kind == "target":
            disturbed = self.target_offset(end) is not None
            return disturbed, disturbed
        return pushed, self.onset_between(start, end)

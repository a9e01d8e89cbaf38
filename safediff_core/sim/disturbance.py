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

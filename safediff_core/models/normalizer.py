"""The normaliser of the learned planners' inputs and labels, stored as JSON in every checkpoint.

Normalisation follows LeRobot's hard-won lessons: min/max per dimension mapped to [-1, 1], with a
floor on the range so a constant dimension (the door height, a quaternion component that never
moves) becomes 0 instead of dividing by zero; forces get one symmetric scale per axis. The
normaliser is fitted on the training episodes only and saved as JSON next to every checkpoint.

Planned positions are expressed relative to the tool position at the time of the observation
(``label_frame = "tool"``): the planner still outputs states, but the network learns offsets of a
few centimetres instead of re-deriving the absolute workspace position from its input (in a first
quick-profile run with absolute positions, 6 epochs left plans 9-14 cm off even on training data).
Quaternions stay absolute by default. ``label_frame = "tool_pose"`` makes them relative to the tool's
too (``q_rel = q_plan * q_tool^-1``, a turn of a few degrees instead of any door orientation): with the
same training budget (quick, 3 epochs, seed 0) it did worse in closed loop (validation rollouts 25% /
16.0 N against 45% / 13.6 N with absolute quaternions), so it stays an option. The checkpoint's
normaliser carries the frame, so the planner decodes what the network was trained on.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.sim.transforms import quat_conjugate, quat_multiply

LABEL_FRAMES = ("tool", "tool_pose", "world")
RANGE_FLOOR = 1e-3
"""Smallest min/max range treated as informative (state units: m, rad, m/s)."""
FORCE_FLOOR_N = 1.0
"""Smallest force scale (N)."""


@dataclass(frozen=True)
class Normalizer:
    """Per-dimension affine maps of states, labels and forces (plain lists so it is JSON)."""

    state_min: list[float]
    state_max: list[float]
    label_min: list[list[float]]
    """Per planned step and dimension, (L, 7): the first states of a plan vary over a few centimetres,
    the last over ~20 cm, and one range for all would spend the network's precision on the far end."""
    label_max: list[list[float]]
    force_scale: list[float]
    label_frame: str = "tool"
    """``"tool"``: label positions relative to the current tool position, quaternions absolute;
    ``"tool_pose"``: orientations relative to the tool's too; ``"world"``: both absolute."""

    def __post_init__(self) -> None:
        if self.label_frame not in LABEL_FRAMES:
            raise ConfigError(f"Normalizer.label_frame must be one of {LABEL_FRAMES}, got {self.label_frame!r}")
        state, label, force = np.shape(self.state_min), np.shape(self.label_min), np.shape(self.force_scale)
        if np.shape(self.state_max) != state or np.shape(self.label_max) != label:
            raise ConfigError("Normalizer: the min and max of the states (and of the labels) must have one shape")
        if len(state) != 1 or len(label) not in (1, 2) or label[-1:] != (7,) or force != (3,):
            raise ConfigError(
                f"Normalizer needs a state range of one list, label ranges of 7 numbers per planned state and a "
                f"force scale of 3, got shapes {state}, {label} and {force}"
            )

    @staticmethod
    def to_frame(labels: np.ndarray, states: np.ndarray, frame: str, sign: float) -> np.ndarray:
        """World-frame labels -> ``frame`` (``sign`` -1) or back (``sign`` +1): positions shifted by the
        tool position, and for ``"tool_pose"`` quaternions turned by the tool's inverse orientation."""
        if frame == "world":
            return labels
        states = np.asarray(states, dtype=np.float32)
        out = np.array(labels, dtype=np.float32, copy=True)
        out[..., :3] += sign * states[..., None, :3]
        if frame == "tool_pose":
            tool = states[..., None, 3:7]
            out[..., 3:] = quat_multiply(out[..., 3:], tool if sign > 0 else quat_conjugate(tool))
            if sign < 0:  # q and -q are one turn: keep the small one's hemisphere (w >= 0) so ranges stay tight
                out[..., 3:] *= np.where(out[..., 6:7] < 0.0, -1.0, 1.0)
        return out

    @classmethod
    def fit(cls, states: np.ndarray, labels: np.ndarray, forces: np.ndarray, label_frame: str = "tool") -> Normalizer:
        """Fit on training arrays: states (N, 27), labels (N, L, 7), forces (N, K, 3)."""
        labels = cls.to_frame(labels, states, label_frame, -1.0)
        force_scale = np.maximum(np.abs(forces.reshape(-1, 3)).max(axis=0), FORCE_FLOOR_N)
        return cls(
            state_min=states.min(axis=0).tolist(),
            state_max=states.max(axis=0).tolist(),
            label_min=labels.min(axis=0).tolist(),
            label_max=labels.max(axis=0).tolist(),
            force_scale=force_scale.tolist(),
            label_frame=label_frame,
        )

    @staticmethod
    def _scale(lo: list[float], hi: list[float]) -> tuple[np.ndarray, np.ndarray]:
        lo_a, hi_a = np.asarray(lo, dtype=np.float32), np.asarray(hi, dtype=np.float32)
        return lo_a, np.maximum(hi_a - lo_a, RANGE_FLOOR)

    def normalize_state(self, x: np.ndarray) -> np.ndarray:
        lo, span = self._scale(self.state_min, self.state_max)
        return (2.0 * (x - lo) / span - 1.0).astype(np.float32)

    def normalize_label(self, label: np.ndarray, state: np.ndarray) -> np.ndarray:
        """World-frame label (..., L, 7) observed at ``state`` (..., 27) -> network units."""
        lo, span = self._scale(self.label_min, self.label_max)
        x = self.to_frame(label, state, self.label_frame, -1.0)
        return (2.0 * (x - lo) / span - 1.0).astype(np.float32)

    def unnormalize_label(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Network output (..., L, 7) planned at ``state`` (..., 27) -> world-frame states."""
        lo, span = self._scale(self.label_min, self.label_max)
        return self.to_frame((x + 1.0) * 0.5 * span + lo, state, self.label_frame, 1.0).astype(np.float32)

    def normalize_force(self, x: np.ndarray) -> np.ndarray:
        return (x / np.asarray(self.force_scale, dtype=np.float32)).astype(np.float32)

    @classmethod
    def load(cls, path: Path) -> Normalizer:
        """Read a normaliser saved as JSON; a missing, unreadable or foreign file raises a
        :class:`~safediff_core.errors.ConfigError` naming it."""
        path = Path(path)
        try:
            return cls(**json.loads(path.read_text()))
        except FileNotFoundError as err:
            raise ConfigError(f"{path} is missing") from err
        except (json.JSONDecodeError, UnicodeDecodeError, TypeError) as err:
            raise ConfigError(f"{path} is not a safediff normaliser: {err}") from err

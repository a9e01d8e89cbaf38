"""The paper's domain-randomisation table (SafeDoorManip50k, App. A) and per-episode draws.

Every draw is recorded in an :class:`EpisodeParams`, so an episode can be rebuilt from its record
alone and the dataset index can show the distribution of every parameter.

Our reading of the table's vague entries (also in ``docs/design.md``):

* hinge friction "U(1, 10) N" is a Coulomb friction **torque** in N m (Isaac Gym joint friction);
* hinge stiffness U(1, 10) is in N m / rad;
* "e ~ U(1.2, 1.8)" is the decay rate ``k`` (1/s) of the perturbation ``A = a exp(-k (t - t0))``;
* the light level U(0.3, 0.7) is the renderer's ambient coefficient.

One deliberate change: the door position offsets are normal as in the paper but with **half the
paper's standard deviations** (0.04, 0.03, 0.03 m instead of 0.08, 0.06, 0.06) and **truncated at two
of them**. Pulling a 0.6 m door 40 degrees open moves the handle about 0.4 m towards the arm; with
the paper's offsets on top, the iiwa14's elbow reaches its joint limit (we measured the oracle
failing on 11 to 15 of 36 corner cases at 1.5 of the paper's sigmas, and on 2 to 3 of 36 at 2 of
the halved ones). The paper's Isaac Gym scene placed its arm differently and did not face this limit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.sim.stiffness import PAPER_ARM_STIFFNESS


@dataclass(frozen=True)
class RandomizationConfig:
    """Distributions of the randomised quantities; defaults are the paper's table."""

    scale_range: tuple[float, float] = (0.8, 1.0)
    """Door scale, uniform."""
    position_std: tuple[float, float, float] = (0.04, 0.03, 0.03)
    """Std (m) of the door position offset along x, y, z: half the paper's (see module docstring)."""
    position_truncation: float = 2.0
    """Offsets are clipped to this many standard deviations (our change; see module docstring)."""
    hinge_friction_range: tuple[float, float] = (1.0, 10.0)
    """Coulomb friction torque of the hinge, N m, uniform."""
    hinge_stiffness_range: tuple[float, float] = (1.0, 10.0)
    """Hinge spring stiffness, N m / rad, uniform."""
    ee_stiffness: tuple[float, float] = (PAPER_ARM_STIFFNESS, 100.0)
    """Translational impedance stiffness, N/m: (mean, std) of a normal."""
    ee_damping: tuple[float, float] = (100.0, 10.0)
    """Translational impedance damping, N s/m: (mean, std) of a normal."""
    light_range: tuple[float, float] = (0.3, 0.7)
    """Ambient light coefficient of the renderer, uniform."""
    perturbation_amplitude_range: tuple[float, float] = (0.003, 0.018)
    """Initial amplitude ``a`` (m) of each expert perturbation cycle, uniform."""
    perturbation_decay_range: tuple[float, float] = (1.2, 1.8)
    """Decay rate ``k`` (1/s) of each perturbation cycle, uniform."""
    perturbation_cycles: tuple[int, int] = (5, 6)
    """Number of perturbation cycles per episode, inclusive range."""
    perturbation_rotation_range: tuple[float, float] = (0.05, 0.20)
    """Initial angle (rad, 3-11 degrees) by which each cycle also turns the executed orientation, about a
    random axis, uniform; it decays with the cycle's ``k``. ``(0, 0)``: position-only perturbations."""
    perturbation_window_s: float = 2.4
    """The cycles start at evenly spaced (jittered) times in [0.3 s, 0.3 s + window]: the smallest doors
    reach the goal angle after about 2 s, so a window spanning the whole time limit would leave most
    of their cycles unplayed."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name.endswith("_range") and not value[0] <= value[1]:
                raise ConfigError(f"RandomizationConfig.{field.name} must be (low, high), got {value}")
        if self.position_truncation <= 0:
            raise ConfigError(f"RandomizationConfig.position_truncation must be > 0, got {self.position_truncation}")


@dataclass(frozen=True)
class EpisodeParams:
    """One episode's randomised parameters: the full record of what was drawn."""

    door_id: int
    scale: float
    position_offset: tuple[float, float, float]
    hinge_friction: float
    hinge_stiffness: float
    ee_stiffness: float
    ee_damping: float
    light: float
    perturbation_amplitudes: tuple[float, ...]
    perturbation_decays: tuple[float, ...]
    perturbation_directions: tuple[float, ...]
    """Angle (rad) of each cycle's offset direction in the plane orthogonal to the arc tangent."""
    perturbation_starts: tuple[float, ...]
    """Start time (s) of each cycle within the episode."""
    perturbation_rotations: tuple[tuple[float, float, float], ...] = ()
    """Rotation vector (axis x initial angle, rad) of each cycle's orientation offset; empty when the
    perturbations move the position only."""

    def as_flat_dict(self) -> dict[str, float | int]:
        """Scalar columns for a pandas index (tuples become ``name_i`` columns or counts)."""
        out: dict[str, float | int] = {
            "door_id": self.door_id,
            "scale": self.scale,
            "offset_x": self.position_offset[0],
            "offset_y": self.position_offset[1],
            "offset_z": self.position_offset[2],
            "hinge_friction": self.hinge_friction,
            "hinge_stiffness": self.hinge_stiffness,
            "ee_stiffness": self.ee_stiffness,
            "ee_damping": self.ee_damping,
            "light": self.light,
            "perturbation_cycles": len(self.perturbation_amplitudes),
        }
        if self.perturbation_amplitudes:
            out["perturbation_amplitude_mean"] = float(np.mean(self.perturbation_amplitudes))
            out["perturbation_decay_mean"] = float(np.mean(self.perturbation_decays))
        return out


def draw_episode_params(
    rng: np.random.Generator, door_id: int, config: RandomizationConfig, duration_s: float
) -> EpisodeParams:
    """Draw one episode's parameters from ``config``; the perturbation cycles span ``duration_s``.

    The draw order is fixed, so a seed always gives the same episode.
    """
    scale = float(rng.uniform(*config.scale_range))
    std = np.asarray(config.position_std)
    offset = np.clip(rng.normal(0.0, std), -config.position_truncation * std, config.position_truncation * std)
    friction = float(rng.uniform(*config.hinge_friction_range))
    stiffness = float(rng.uniform(*config.hinge_stiffness_range))
    ee_k = float(rng.normal(*config.ee_stiffness))
    ee_d = float(rng.normal(*config.ee_damping))
    light = float(rng.uniform(*config.light_range))
    n_cycles = int(rng.integers(config.perturbation_cycles[0], config.perturbation_cycles[1] + 1))
    amplitudes = rng.uniform(*config.perturbation_amplitude_range, size=n_cycles)
    decays = rng.uniform(*config.perturbation_decay_range, size=n_cycles)
    directions = rng.uniform(0.0, 2.0 * np.pi, size=n_cycles)
    # Cycles start at evenly spaced times with a little jitter, the first after 0.3 s of travel.
    slot = min(duration_s, config.perturbation_window_s) / n_cycles
    starts = 0.3 + slot * np.arange(n_cycles) + rng.uniform(0.0, 0.3 * slot, size=n_cycles)
    rotations: tuple[tuple[float, float, float], ...] = ()
    if config.perturbation_rotation_range[1] > 0.0:
        # From a child stream: the episode's own stream is not advanced, so everything drawn after the
        # parameters (the disturbance impulses) stays what it was before orientation cycles existed.
        (child,) = rng.spawn(1)
        axes = child.normal(size=(n_cycles, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        angles = child.uniform(*config.perturbation_rotation_range, size=n_cycles)
        rotations = tuple(tuple(float(x) for x in v) for v in axes * angles[:, None])
    return EpisodeParams(
        door_id=int(door_id),
        scale=scale,
        position_offset=tuple(float(x) for x in offset),
        hinge_friction=friction,
        hinge_stiffness=stiffness,
        ee_stiffness=ee_k,
        ee_damping=ee_d,
        light=light,
        perturbation_amplitudes=tuple(float(x) for x in amplitudes),
        perturbation_decays=tuple(float(x) for x in decays),
        perturbation_directions=tuple(float(x) for x in directions),
        perturbation_starts=tuple(float(x) for x in np.minimum(starts, duration_s)),
        perturbation_rotations=rotations,
    )

"""A force-sensor model: what a real arm's force estimate adds to the true handle force.

The main simulator hands the planner the exact constraint force. A real KUKA iiwa14 estimates the
end-effector force from its joint torque sensors, and that estimate is noisy, offset, drifts with
temperature and arrives late. :class:`ForceSensor` adds those four effects, so the real-proxy
domain (``safediff_core.sim.domains``) can ask whether a planner trained on clean forces still
calibrates on dirty ones. Metrics always use the *true* force: the sensor shapes what the planner
sees, never how it is scored.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from safediff_core.errors import ConfigError


@dataclass(frozen=True)
class ForceSensorConfig:
    """Errors of the measured handle force, all in the world frame."""

    noise_std_n: float = 0.0
    """White noise per reading and axis, N."""
    bias_std_n: float = 0.0
    """Per-episode constant offset per axis, drawn N(0, bias_std), N."""
    drift_std_n_per_s: float = 0.0
    """Per-episode linear drift rate per axis, drawn N(0, drift_std), N/s."""
    latency_ticks: int = 0
    """The planner sees the reading of this many control ticks ago (0.1 s each)."""

    def __post_init__(self) -> None:
        if min(self.noise_std_n, self.bias_std_n, self.drift_std_n_per_s) < 0 or self.latency_ticks < 0:
            raise ConfigError(f"ForceSensorConfig values must be >= 0, got {self}")


class ForceSensor:
    """Turns true force readings into measured ones, one control tick at a time.

    Its randomness is a stream of its own (seeded from the episode seed), so adding a sensor to an
    environment never changes the episode's other draws.
    """

    def __init__(self, config: ForceSensorConfig) -> None:
        self.config = config
        self._rng = np.random.default_rng(0)
        self._bias = np.zeros(3)
        self._drift = np.zeros(3)
        self._delay: deque[np.ndarray] = deque()

    def reset(self, seed: int, first_reading: np.ndarray) -> np.ndarray:
        """Start an episode: draw bias and drift, fill the delay line with ``first_reading``."""
        cfg = self.config
        self._rng = np.random.default_rng([seed, 0xF0A5E])
        self._bias = self._rng.normal(0.0, cfg.bias_std_n, size=3) if cfg.bias_std_n else np.zeros(3)
        self._drift = self._rng.normal(0.0, cfg.drift_std_n_per_s, size=3) if cfg.drift_std_n_per_s else np.zeros(3)
        self._delay = deque([np.asarray(first_reading, dtype=float)] * (cfg.latency_ticks + 1))
        return self.measure(first_reading, 0.0, push=False)

    def measure(self, true_force: np.ndarray, t: float, push: bool = True) -> np.ndarray:
        """The measurement available at time ``t`` (s) after the true reading ``true_force`` arrived."""
        if push:
            self._delay.append(np.asarray(true_force, dtype=float))
            self._delay.popleft()
        reading = self._delay[0] + self._bias + self._drift * t
        if self.config.noise_std_n:
            reading = reading + self._rng.normal(0.0, self.config.noise_std_n, size=3)
        return reading

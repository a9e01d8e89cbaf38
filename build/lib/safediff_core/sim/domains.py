"""Domains: the main simulator and the real-proxy domain, each a named, documented configuration.

The paper fine-tunes on 110 demonstrations from a real KUKA iiwa14. We have no real arm, so the
**real-proxy domain** is a deliberately shifted simulator: every way in which a lab differs from our
main simulator is one parameter below, with the main simulator's value beside it
(:func:`domain_shift_table`). It is a stand-in for a reality gap, never "real" without the qualifier.

A scenario split belongs to one domain (the split table, :mod:`safediff_core.task.splits`): ``proxy_*``
splits run in the real-proxy domain, all others in the main simulator. Generation, training rollouts
and evaluation all build their environment through :meth:`Domain.env_config`, so a split can never
be run in the wrong domain by accident.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from safediff_core.errors import ConfigError
from safediff_core.sim.env import CameraConfig, DisturbanceConfig, EnvConfig
from safediff_core.sim.force_sensor import ForceSensorConfig
from safediff_core.sim.randomization import RandomizationConfig

_MAIN_ENV = EnvConfig()


@dataclass(frozen=True)
class Domain:
    """Everything about the world that is not the scenario: camera, physics ranges, sensor, gains."""

    name: str
    summary: str
    camera: CameraConfig = field(default_factory=CameraConfig)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    force_sensor: ForceSensorConfig | None = None
    rot_stiffness: float = _MAIN_ENV.rot_stiffness
    rot_damping: float = _MAIN_ENV.rot_damping

    def env_config(
        self,
        door_ids: tuple[int, ...],
        *,
        render: bool = True,
        image_size: int | None = None,
        disturbance: DisturbanceConfig | None = None,
    ) -> EnvConfig:
        """The environment of this domain for ``door_ids`` (no camera when ``render`` is False)."""
        camera = None
        if render:
            camera = (
                self.camera
                if image_size is None
                else dataclasses.replace(self.camera, width=image_size, height=image_size)
            )
        return EnvConfig(
            camera=camera,
            randomization=self.randomization,
            door_ids=door_ids,
            disturbance=disturbance,
            rot_stiffness=self.rot_stiffness,
            rot_damping=self.rot_damping,
            force_sensor=self.force_sensor,
        )


SIM = Domain("sim", "the main simulator (SafeDoorManip-style randomisation, exact force readings)")

REAL_PROXY = Domain(
    "real_proxy",
    "a shifted simulator standing in for a real lab: its own three doors, a noisy, biased, drifting and late "
    "force estimate, another camera pose and a warm light, softer impedance gains, stiffer hinges",
    camera=CameraConfig(
        eye=(0.2, -1.1, 1.2),
        target=(0.68, 0.04, 0.52),
        fov_deg=60.0,
        light_direction=(0.8, -1.0, 1.6),
        light_colour=(1.0, 0.88, 0.72),
    ),
    randomization=RandomizationConfig(
        scale_range=(0.9, 0.9),
        hinge_friction_range=(3.0, 12.0),
        hinge_stiffness_range=(3.0, 12.0),
        ee_stiffness=(2600.0, 150.0),
        ee_damping=(85.0, 8.0),
        light_range=(0.25, 0.5),
    ),
    force_sensor=ForceSensorConfig(noise_std_n=0.4, bias_std_n=1.0, drift_std_n_per_s=0.3, latency_ticks=2),
    rot_stiffness=40.0,
    rot_damping=0.08,
)
"""The real-proxy domain. Why each value:

* doors 57-59 (``safediff_core.sim.doors.PROXY_DOORS``), one size each (a real door does not rescale
  between trials: ``scale_range`` is the single value 0.9);
* force estimate as from joint torque sensors: 0.4 N white noise, a per-episode bias of ~1 N per
  axis, ~0.3 N/s drift and two policy ticks (0.2 s) of latency;
* camera 12 cm to the side and 10 cm higher, a narrower field of view, light from the other side
  with a warm cast, dimmer ambient light;
* impedance gains about 15-20% softer (2600 N/m, 85 N s/m; rotational 40 N m/rad, 0.08 N m s/rad):
  a lab tunes its own controller;
* hinge friction U(3, 12) N m and stiffness U(3, 12) N m/rad, partly outside training's U(1, 10).
  (With U(4, 14) / U(5, 15) and 2400 N/m the oracle itself stalled below 30 degrees in 4 of 10 trials:
  the door must stay openable in 4.5 s for the table to measure planners, not the time limit.)
"""

DOMAINS: dict[str, Domain] = {d.name: d for d in (SIM, REAL_PROXY)}

SHIFT_GROUPS: dict[str, tuple[str, ...]] = {
    "camera and light": ("camera", "randomization.light_range"),
    "force sensor": ("force_sensor",),
    "controller gains": (
        "randomization.ee_stiffness",
        "randomization.ee_damping",
        "rot_stiffness",
        "rot_damping",
    ),
    "hinges": ("randomization.hinge_friction_range", "randomization.hinge_stiffness_range"),
    "door size": ("randomization.scale_range",),
}
"""The real-proxy domain's shifts in groups a lab would name, as ``Domain`` field paths: the
per-shift ablation (notebook 06) applies one group at a time. Together they are every parameter in
which the two domains differ (a test checks that none escapes)."""


def partial_domain(groups: tuple[str, ...], base: Domain = SIM, shifted: Domain = REAL_PROXY) -> Domain:
    """``base`` with only the named :data:`SHIFT_GROUPS` taken from ``shifted`` (the ablation's
    domains: ``()`` is the base domain, every group the shifted one)."""
    unknown = set(groups) - set(SHIFT_GROUPS)
    if unknown:
        raise ConfigError(f"unknown shift group(s) {sorted(unknown)}: choose from {', '.join(SHIFT_GROUPS)}")
    domain_changes: dict = {}
    randomization_changes: dict = {}
    for group in groups:
        for path in SHIFT_GROUPS[group]:
            owner, _, name = path.rpartition(".")
            if owner:
                randomization_changes[name] = getattr(shifted.randomization, name)
            else:
                domain_changes[name] = getattr(shifted, name)
    name = "+".join(groups) if groups else "none"
    return dataclasses.replace(
        base,
        name=f"{base.name} with {shifted.name}'s {name}",
        summary=f"{base.summary}; from {shifted.name}: {', '.join(groups) or 'nothing'}",
        randomization=dataclasses.replace(base.randomization, **randomization_changes),
        **domain_changes,
    )


def domain_shift_table(base: Domain = SIM, shifted: Domain = REAL_PROXY) -> list[dict[str, str]]:
    """One row per parameter that differs between two domains: (parameter, base value, shifted value)."""
    rows = []

    def compare(prefix: str, a, b) -> None:
        if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b) and type(a) is type(b):
            for f in dataclasses.fields(a):
                compare(f"{prefix}.{f.name}", getattr(a, f.name), getattr(b, f.name))
        elif a != b:
            rows.append({"parameter": prefix.lstrip("."), base.name: str(a), shifted.name: str(b)})

    for f in dataclasses.fields(Domain):
        if f.name not in ("name", "summary"):
            compare(f.name, getattr(base, f.name), getattr(shifted, f.name))
    return rows

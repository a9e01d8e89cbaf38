"""Procedural doors: the ``DoorSpec`` dataclass, the 57-door catalogue and URDF generation.

The paper assembles 57 doors (45 seen in training, 12 unseen) from UniDoorManip assets. Those assets
are not redistributable here, so our doors are procedural: a box panel on a vertical hinge with one
of four handle types. What matters for the research question is kept:

* The **handle radius** (hinge axis to grasp point) is ``width * scale - handle_inset``. Width and
  inset vary independently, and ``scale`` is drawn per episode, so the radius cannot be read off a
  door's colour: a planner has to see (or feel) the geometry.
* **Unseen doors differ in appearance and size.** They use their own colour family (saturated
  colours; the orange, where it is drawn with a wood grain, comes close to the seen woods), and 8 of the 12
  lie at or past the edges of the seen width range (4 narrower, 4 wider), so vision alone has to
  extrapolate, which is exactly where the paper's vision-only ablation collapses (SuR 78.9 -> 51.5).

Door frame convention (door base frame, before ``globalScaling``): origin on the hinge axis at the
bottom of the panel, ``+x`` pointing away from the robot (the panel's back), ``+z`` up. The panel
extends along ``-y`` from a ``left`` hinge (as seen by the robot, which looks along ``+x``) and
along ``+y`` from a ``right`` hinge. The door opens towards the robot; the joint coordinate ``q``
is positive when opening, which makes the hinge axis ``-z`` for left and ``+z`` for right hinges.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from safediff_core.errors import ConfigError
from safediff_core.utils.atomic import atomic_path, write_text_atomic

HingeSide = Literal["left", "right"]
HandleType = Literal["bar", "lever", "knob", "pull"]
TextureKind = Literal["plain", "wood", "panels", "noise"]

HANDLE_TYPES: tuple[HandleType, ...] = ("bar", "lever", "knob", "pull")
N_SEEN = 45
N_UNSEEN = 12
SEEN_WIDTH_RANGE = (0.46, 0.62)
"""Panel widths (m, before scale) of the seen doors; unseen doors go down to 0.38 and up to 0.68."""
DOOR_JOINT_LOWER = -0.5
"""Hinge lower limit (rad). Below zero so that the closed stop never fights the friction motor."""
DOOR_JOINT_UPPER = 1.75
"""Hinge upper limit (rad), about 100 degrees: far beyond any task goal."""
URDF_FORMAT_VERSION = 1
"""Bumped whenever the generated URDF changes, so stale cache files are never reused."""
MAX_GRASP_SHIFT_M = 0.06
"""The farthest the fingers may hold a handle from its centre along the panel (m): half the lever's
12 cm, beyond which they would close on the panel, not the handle."""


def check_grasp_shift(value: float, name: str) -> float:
    """``value`` (m) unless it is not finite or farther than :data:`MAX_GRASP_SHIFT_M` from the
    handle's centre: then one :class:`ConfigError` line naming ``name``."""
    if not isinstance(value, int | float) or not abs(value) <= MAX_GRASP_SHIFT_M:
        raise ConfigError(f"{name} must lie in [-{MAX_GRASP_SHIFT_M:g}, {MAX_GRASP_SHIFT_M:g}] m, got {value}")
    return float(value)


@dataclass(frozen=True)
class DoorSpec:
    """Everything needed to build one door; all lengths in metres before the episode's scale."""

    door_id: int
    """Index into the catalogue, 0..56 (0..44 seen, 45..56 unseen)."""
    seen: bool
    """True for the 45 training doors."""
    width: float
    """Panel width from the hinge axis to the free edge."""
    height: float
    """Panel height."""
    thickness: float
    """Panel thickness."""
    hinge_side: HingeSide
    """Side of the hinge as seen from the robot."""
    handle_type: HandleType
    """Visual handle style; the grasp point is the handle's centre in every case."""
    handle_inset: float
    """Distance from the panel's free edge to the grasp point, along the panel."""
    handle_height: float
    """Height of the grasp point above the panel's bottom edge."""
    handle_depth: float
    """Stand-off of the grasp point in front of the panel's front face."""
    panel_rgb: tuple[float, float, float]
    """Base colour of the panel."""
    handle_rgb: tuple[float, float, float]
    """Colour of the handle."""
    texture: TextureKind
    """Procedural texture pattern drawn on the panel."""
    texture_seed: int
    """Seed of the texture pattern."""
    panel_mass: float
    """Panel mass in kg (PyBullet's ``globalScaling`` leaves masses unchanged)."""
    proxy: bool = False
    """True for the three real-proxy doors (ids 57-59), which belong to no simulation split."""

    def __post_init__(self) -> None:
        if self.hinge_side not in ("left", "right"):
            raise ConfigError(f"DoorSpec.hinge_side must be 'left' or 'right', got {self.hinge_side!r}")
        if self.handle_type not in HANDLE_TYPES:
            raise ConfigError(f"DoorSpec.handle_type must be one of {HANDLE_TYPES}, got {self.handle_type!r}")
        if not 0.0 < self.handle_inset < self.width:
            raise ConfigError(f"DoorSpec.handle_inset must lie inside the panel, got {self.handle_inset}")

    @property
    def side_sign(self) -> float:
        """-1 for a left hinge (panel along -y), +1 for a right hinge (panel along +y)."""
        return -1.0 if self.hinge_side == "left" else 1.0

    @property
    def hinge_axis(self) -> tuple[float, float, float]:
        """Joint axis in the door frame that makes positive ``q`` open the door towards the robot."""
        return (0.0, 0.0, self.side_sign)

    def grasp_point(self, scale: float = 1.0, shift: float = 0.0) -> np.ndarray:
        """Grasp point relative to the hinge origin, in the door frame at ``q = 0``: the handle's centre,
        or ``shift`` metres from it along the panel (+ away from the hinge: a longer radius), where
        fingers that close off the handle's centre hold it."""
        centre = scale * np.array(
            [
                -(0.5 * self.thickness + self.handle_depth),
                self.side_sign * (self.width - self.handle_inset),
                self.handle_height,
            ]
        )
        return centre + np.array([0.0, self.side_sign * shift, 0.0])

    def radius(self, scale: float = 1.0) -> float:
        """Horizontal distance from the hinge axis to the grasp point: the radius of the handle's arc."""
        return float(np.linalg.norm(self.grasp_point(scale)[:2]))

    @property
    def name(self) -> str:
        split = ("proxy_" if self.proxy else "") + ("seen" if self.seen else "unseen")
        return f"door_{self.door_id:02d}_{split}_{self.handle_type}_{self.hinge_side}"


# Colour families: seen doors are woods, whites and greys; unseen doors are saturated colours.
_SEEN_COLOURS = [
    (0.55, 0.36, 0.20),
    (0.70, 0.50, 0.30),
    (0.40, 0.26, 0.15),
    (0.85, 0.83, 0.78),
    (0.62, 0.62, 0.60),
    (0.78, 0.66, 0.48),
    (0.30, 0.30, 0.32),
    (0.92, 0.90, 0.86),
]
_UNSEEN_COLOURS = [
    (0.15, 0.35, 0.75),
    (0.20, 0.60, 0.30),
    (0.75, 0.18, 0.18),
    (0.55, 0.25, 0.65),
    (0.10, 0.55, 0.60),
    (0.85, 0.55, 0.10),
]
_HANDLE_COLOURS = [(0.75, 0.75, 0.78), (0.15, 0.15, 0.15), (0.80, 0.65, 0.25)]
_SEEN_TEXTURES: tuple[TextureKind, ...] = ("plain", "wood", "panels")
_UNSEEN_TEXTURES: tuple[TextureKind, ...] = ("noise", "panels", "wood", "plain")


def _make_spec(door_id: int, seen: bool, width: float, rng: np.random.Generator) -> DoorSpec:
    colours = _SEEN_COLOURS if seen else _UNSEEN_COLOURS
    textures = _SEEN_TEXTURES if seen else _UNSEEN_TEXTURES
    height = float(rng.uniform(0.9, 1.2))
    thickness = float(rng.uniform(0.025, 0.045))
    return DoorSpec(
        door_id=door_id,
        seen=seen,
        width=round(width, 4),
        height=round(height, 4),
        thickness=round(thickness, 4),
        hinge_side="left" if rng.random() < 0.5 else "right",
        handle_type=HANDLE_TYPES[int(rng.integers(len(HANDLE_TYPES)))],
        handle_inset=round(float(rng.uniform(0.04, 0.11)), 4),
        handle_height=round(float(rng.uniform(0.45, 0.55)) * height, 4),
        handle_depth=round(float(rng.uniform(0.05, 0.08)), 4),
        panel_rgb=colours[int(rng.integers(len(colours)))],
        handle_rgb=_HANDLE_COLOURS[int(rng.integers(len(_HANDLE_COLOURS)))],
        texture=textures[int(rng.integers(len(textures)))],
        texture_seed=int(rng.integers(2**31 - 1)),
        panel_mass=round(float(rng.uniform(4.0, 9.0)), 3),
    )


def _build_catalogue() -> tuple[DoorSpec, ...]:
    rng = np.random.default_rng(20250057)
    seen_widths = np.linspace(*SEEN_WIDTH_RANGE, N_SEEN)
    rng.shuffle(seen_widths)
    specs = [_make_spec(i, True, float(w), rng) for i, w in enumerate(seen_widths)]
    # Unseen: 4 inside the seen range (new looks only), 4 narrower, 4 wider than any seen door.
    unseen_widths = np.concatenate([np.linspace(0.50, 0.58, 4), np.linspace(0.38, 0.43, 4), np.linspace(0.64, 0.68, 4)])
    specs += [_make_spec(N_SEEN + i, False, float(w), rng) for i, w in enumerate(unseen_widths)]
    return tuple(specs)


CATALOGUE: tuple[DoorSpec, ...] = _build_catalogue()
SEEN_DOOR_IDS: tuple[int, ...] = tuple(s.door_id for s in CATALOGUE if s.seen)
UNSEEN_DOOR_IDS: tuple[int, ...] = tuple(s.door_id for s in CATALOGUE if not s.seen)


def _build_proxy_doors() -> tuple[DoorSpec, ...]:
    """The real-proxy domain's three doors, the stand-ins for the paper's three real doors.

    Colours from neither catalogue family (a pale green, a dark teal, a brick red) and radii of their
    own: the "seen" one (used for fine-tuning) has a width inside the seen range, the two unseen ones
    one narrower and one wider than most of the catalogue. Hinge side and handle are fixed by hand so
    the set covers both sides, as three real doors in one lab would.
    """
    rng = np.random.default_rng(20250003)
    layout = [  # (door id, seen, width, hinge side, handle, inset, panel colour, texture)
        (57, True, 0.55, "right", "lever", 0.07, (0.62, 0.78, 0.55), "panels"),
        (58, False, 0.45, "left", "bar", 0.06, (0.12, 0.38, 0.42), "plain"),
        (59, False, 0.64, "right", "pull", 0.09, (0.62, 0.22, 0.16), "wood"),
    ]
    doors = []
    for door_id, seen, width, side, handle, inset, rgb, texture in layout:
        height = round(float(rng.uniform(0.95, 1.15)), 4)
        doors.append(
            DoorSpec(
                door_id=door_id,
                seen=seen,
                width=width,
                height=height,
                thickness=round(float(rng.uniform(0.03, 0.045)), 4),
                hinge_side=side,
                handle_type=handle,
                handle_inset=inset,
                handle_height=round(0.5 * height, 4),
                handle_depth=round(float(rng.uniform(0.05, 0.08)), 4),
                panel_rgb=rgb,
                handle_rgb=(0.85, 0.85, 0.88),
                texture=texture,
                texture_seed=int(rng.integers(2**31 - 1)),
                panel_mass=round(float(rng.uniform(6.0, 12.0)), 3),
                proxy=True,
            )
        )
    return tuple(doors)


PROXY_DOORS: tuple[DoorSpec, ...] = _build_proxy_doors()
PROXY_SEEN_DOOR_IDS: tuple[int, ...] = tuple(s.door_id for s in PROXY_DOORS if s.seen)
PROXY_UNSEEN_DOOR_IDS: tuple[int, ...] = tuple(s.door_id for s in PROXY_DOORS if not s.seen)


_STRESS_COLOURS = [
    (0.90, 0.45, 0.65),  # pink
    (0.92, 0.85, 0.20),  # yellow
    (0.10, 0.12, 0.30),  # navy
    (0.55, 0.80, 0.20),  # lime
    (0.70, 0.65, 0.90),  # lavender
]


def _build_stress_doors() -> tuple[DoorSpec, ...]:
    """The out-of-catalogue stress doors (the ``stress`` split: evaluation only), defined before any
    model was measured on them. Each lies outside the catalogue in one geometric way and in its colour:

    * 4 narrower than any catalogue door (0.33-0.36 m against the catalogue's 0.38) and 4 wider
      (0.70-0.73 against 0.68): a radius vision has to extrapolate further than ``test_unseen`` asks;
    * 4 of catalogue widths with the handle lower or higher on the panel (40 or 60 % of its height,
      the catalogue's 45-55 %) and nearer the free edge or farther from it (insets 2.5 or 12.5 cm, the
      catalogue's 4-11): a grasp point the camera sees elsewhere than it ever did;
    * panel colours of neither family (pink, yellow, navy, lime, lavender; the seen woods, whites and
      greys and the unseen saturated colours are both avoided, and the real-proxy doors' too).

    Everything else is drawn as the catalogue draws it (height, thickness, hinge side, handle type and
    depth, handle colour, texture, mass). All lie within the arm's reach: the oracle opens at least
    95 % of their scenarios (``tests/unit/test_doors.py``)."""
    rng = np.random.default_rng(20250060)
    first = PROXY_DOORS[-1].door_id + 1
    widths = [0.33, 0.34, 0.35, 0.36, 0.70, 0.71, 0.72, 0.73, 0.48, 0.52, 0.56, 0.60]
    placements = [None] * 8 + [(0.40, 0.025), (0.60, 0.125), (0.40, 0.125), (0.60, 0.025)]
    doors = []
    for i, (width, placement) in enumerate(zip(widths, placements, strict=True)):
        spec = dataclasses.replace(
            _make_spec(first + i, False, width, rng), panel_rgb=_STRESS_COLOURS[i % len(_STRESS_COLOURS)]
        )
        if placement is not None:
            fraction, inset = placement
            spec = dataclasses.replace(spec, handle_height=round(fraction * spec.height, 4), handle_inset=inset)
        doors.append(spec)
    return tuple(doors)


STRESS_DOORS: tuple[DoorSpec, ...] = _build_stress_doors()
STRESS_DOOR_IDS: tuple[int, ...] = tuple(s.door_id for s in STRESS_DOORS)
_ALL_DOORS: tuple[DoorSpec, ...] = CATALOGUE + PROXY_DOORS + STRESS_DOORS


def get_door(door_id: int) -> DoorSpec:
    """Door lookup (the 57 catalogue doors, the 3 real-proxy doors, the 12 stress doors) with an error
    naming the ranges."""
    if not isinstance(door_id, (int, np.integer)) or not 0 <= door_id < len(_ALL_DOORS):
        raise ConfigError(
            f"unknown door id {door_id!r}: valid ids are 0..{len(CATALOGUE) - 1} (catalogue)"
            f", {PROXY_DOORS[0].door_id}..{PROXY_DOORS[-1].door_id} (real-proxy) and "
            f"{STRESS_DOOR_IDS[0]}..{STRESS_DOOR_IDS[-1]} (the stress doors)"
        )
    return _ALL_DOORS[int(door_id)]


def default_cache_dir() -> Path:
    """Where generated URDFs and textures live: ``$SAFEDIFF_CACHE`` or ``~/.cache/safediff``."""
    return Path(os.environ.get("SAFEDIFF_CACHE", Path.home() / ".cache" / "safediff"))


def _spec_hash(spec: DoorSpec) -> str:
    text = repr((URDF_FORMAT_VERSION, dataclasses.astuple(spec)))
    return hashlib.sha1(text.encode()).hexdigest()[:10]


def _box_inertia(mass: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (
        mass * (sy * sy + sz * sz) / 12.0,
        mass * (sx * sx + sz * sz) / 12.0,
        mass * (sx * sx + sy * sy) / 12.0,
    )


def _rgba(rgb: tuple[float, float, float]) -> str:
    return f"{rgb[0]:.3f} {rgb[1]:.3f} {rgb[2]:.3f} 1"


def _handle_visuals(spec: DoorSpec) -> str:
    """Visual elements of the handle link, whose origin is the grasp point."""
    d = spec.handle_depth
    back = 0.5 * d  # the stand-off's centre, between panel face and grasp point
    colour = f'<material name="handle"><color rgba="{_rgba(spec.handle_rgb)}"/></material>'
    parts: list[tuple[str, str]] = []
    if spec.handle_type == "bar":
        parts.append(("0 0 0", '<box size="0.02 0.02 0.14"/>'))
        parts.append((f"{back:.4f} 0 0.06", f'<box size="{d:.4f} 0.015 0.015"/>'))
        parts.append((f"{back:.4f} 0 -0.06", f'<box size="{d:.4f} 0.015 0.015"/>'))
    elif spec.handle_type == "pull":
        parts.append(("0 0 0", '<box size="0.02 0.025 0.30"/>'))
        parts.append((f"{back:.4f} 0 0.13", f'<box size="{d:.4f} 0.02 0.02"/>'))
        parts.append((f"{back:.4f} 0 -0.13", f'<box size="{d:.4f} 0.02 0.02"/>'))
    elif spec.handle_type == "lever":
        parts.append(("0 0 0", '<box size="0.02 0.12 0.02"/>'))
        parts.append((f"{back:.4f} {-spec.side_sign * 0.05:.4f} 0", f'<box size="{d:.4f} 0.02 0.02"/>'))
    else:  # knob
        parts.append(("0 0 0", '<sphere radius="0.03"/>'))
        parts.append((f"{back:.4f} 0 0", f'<box size="{d:.4f} 0.018 0.018"/>'))
    return "\n".join(
        f'    <visual><origin xyz="{xyz}"/><geometry>{geom}</geometry>{colour}</visual>' for xyz, geom in parts
    )


def door_urdf(spec: DoorSpec) -> str:
    """URDF text of a door: a static post, the hinged panel and the handle on a fixed joint.

    There is no collision geometry: every interaction with the robot goes through the grasp
    constraint, so the force we measure is the whole force on the door. The handle sits on its own
    fixed joint so that a force/torque sensor there can cross-check the grasp force.
    """
    s = spec.side_sign
    t, w, h = spec.thickness, spec.width, spec.height
    ixx, iyy, izz = _box_inertia(spec.panel_mass, t, w, h)
    g = spec.grasp_point()
    panel_rgba = _rgba(spec.panel_rgb)
    return f"""<?xml version="1.0"?>
<!-- generated by safediff_core.sim.doors from {spec.name}; do not edit -->
<robot name="{spec.name}">
  <link name="door_post">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 {-s * 0.03:.4f} {0.5 * h:.4f}"/><geometry><box size="0.06 0.06 {h:.4f}"/></geometry>
      <material name="post"><color rgba="0.35 0.35 0.38 1"/></material></visual>
  </link>
  <joint name="door_hinge" type="revolute">
    <parent link="door_post"/><child link="door_panel"/>
    <origin xyz="0 0 0"/><axis xyz="{spec.hinge_axis[0]} {spec.hinge_axis[1]} {spec.hinge_axis[2]}"/>
    <limit lower="{DOOR_JOINT_LOWER}" upper="{DOOR_JOINT_UPPER}" effort="1000" velocity="10"/>
  </joint>
  <link name="door_panel">
    <inertial><origin xyz="0 {s * 0.5 * w:.4f} {0.5 * h:.4f}"/><mass value="{spec.panel_mass}"/>
      <inertia ixx="{ixx:.6f}" ixy="0" ixz="0" iyy="{iyy:.6f}" iyz="0" izz="{izz:.6f}"/></inertial>
    <visual><origin xyz="0 {s * 0.5 * w:.4f} {0.5 * h:.4f}"/><geometry><box size="{t:.4f} {w:.4f} {h:.4f}"/></geometry>
      <material name="panel"><color rgba="{panel_rgba}"/></material></visual>
  </link>
  <joint name="handle_mount" type="fixed">
    <parent link="door_panel"/><child link="door_handle"/>
    <origin xyz="{g[0]:.5f} {g[1]:.5f} {g[2]:.5f}"/>
  </joint>
  <link name="door_handle">
    <inertial><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
{_handle_visuals(spec)}
  </link>
</robot>
"""


def write_urdf(spec: DoorSpec, cache_dir: Path | None = None) -> Path:
    """Write the door's URDF into the cache (atomically) and return its path; reuse it if present."""
    cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    folder = cache_dir / "doors"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{spec.name}_{_spec_hash(spec)}.urdf"
    if not path.exists():
        write_text_atomic(path, door_urdf(spec))
    return path


def texture_image(spec: DoorSpec, size: int = 64) -> np.ndarray:
    """Procedural RGB texture (uint8, size x size x 3) of the panel, deterministic from the spec."""
    rng = np.random.default_rng(spec.texture_seed)
    base = np.asarray(spec.panel_rgb, dtype=float)
    u, v = np.meshgrid(np.linspace(0, 1, size), np.linspace(0, 1, size), indexing="xy")
    if spec.texture == "wood":
        freq = rng.uniform(8, 16)
        phase = rng.uniform(0, 2 * np.pi)
        shade = 0.85 + 0.15 * np.sin(2 * np.pi * freq * u + 2.0 * np.sin(3 * np.pi * v) + phase)
    elif spec.texture == "panels":
        frame = (np.abs(u - 0.5) > 0.38) | (np.abs(v - 0.5) > 0.42) | (np.abs(v - 0.5) < 0.03)
        shade = np.where(frame, 1.0, 0.8)
    elif spec.texture == "noise":
        coarse = rng.uniform(0.7, 1.1, size=(8, 8))
        shade = np.kron(coarse, np.ones((size // 8, size // 8)))
    else:
        shade = np.ones((size, size))
    rgb = np.clip(base[None, None, :] * shade[..., None], 0.0, 1.0)
    return (rgb * 255).astype(np.uint8)


def write_texture(spec: DoorSpec, cache_dir: Path | None = None) -> Path:
    """Write the panel texture as a PNG into the cache (atomically) and return its path."""
    from PIL import Image

    cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    folder = cache_dir / "textures"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{spec.name}_{_spec_hash(spec)}.png"
    if not path.exists():
        with atomic_path(path) as tmp:
            Image.fromarray(texture_image(spec)).save(tmp, format="PNG")
    return path

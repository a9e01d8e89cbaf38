"""The iiwa14 the environment loads: pybullet_data's model, drawn for the camera with decimated meshes.

The camera's cost is the robot's triangles: PyBullet's CPU tiny renderer draws every one of the iiwa's
visual meshes (about 14,800 triangles) for a 64x64 image in which a link spans a few pixels. The
``decimated`` robot draws a fifth of them (``scripts/decimate_robot_meshes.py``, committed under
``assets/iiwa_decimated/``); its collision meshes, inertias and joints are pybullet_data's own, so the
physics, and every trace of a planner that needs no image, is what the ``full`` robot gives.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pybullet_data

from safediff_core.errors import ConfigError
from safediff_core.utils.atomic import write_text_atomic

ROBOT_URDF = "kuka_iiwa/model.urdf"
"""pybullet_data's iiwa14 (relative to its data path)."""
DECIMATED_MESHES = Path(__file__).parent / "assets" / "iiwa_decimated"
ROBOT_MESHES = ("decimated", "full")
"""How the camera draws the robot: a fifth of the triangles (the default), or pybullet_data's meshes."""
FRAMES_VERSION = 2
"""What the camera's images are, for the names of everything made from them (datasets, learned
evaluations): 1, the robot drawn with pybullet_data's full meshes (every record before the decimated
robot); 2, the decimated robot. Bumped whenever the default images change."""
_VISUAL_MESH = re.compile(r'(<visual>.*?<mesh filename=")meshes/(link_\d\.obj)(")', re.S)
_COLLISION_MESH = re.compile(r'(<collision>.*?<mesh filename=")meshes/(link_\d\.stl)(")', re.S)


def robot_urdf(meshes: str, cache_dir: Path) -> str:
    """The URDF to load for a robot drawn with ``meshes`` (:data:`ROBOT_MESHES`): pybullet_data's own
    for ``full``; for ``decimated`` a copy whose visual meshes are the decimated ones and whose every
    other line, collision meshes and inertias included, is the original's, written into ``cache_dir``."""
    if meshes not in ROBOT_MESHES:
        raise ConfigError(f"unknown robot meshes {meshes!r}: choose one of {', '.join(ROBOT_MESHES)}")
    if meshes == "full":
        return ROBOT_URDF
    data = Path(pybullet_data.getDataPath()) / ROBOT_URDF
    text = _VISUAL_MESH.sub(lambda m: f"{m[1]}{DECIMATED_MESHES / m[2]}{m[3]}", data.read_text())
    text = _COLLISION_MESH.sub(lambda m: f"{m[1]}{data.parent / 'meshes' / m[2]}{m[3]}", text)
    if text.count(str(DECIMATED_MESHES)) != 8 or text.count(str(data.parent / "meshes")) != 8:
        raise ConfigError(f"{data} is not the iiwa14 model this project knows (8 visual and 8 collision meshes)")
    path = Path(cache_dir) / "robots" / f"iiwa_decimated_{hashlib.sha1(text.encode()).hexdigest()[:10]}.urdf"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, text)
    return str(path)

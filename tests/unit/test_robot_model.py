"""The camera's decimated robot changes what the camera draws and nothing the physics computes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data
import pytest

from safediff_core.errors import ConfigError
from safediff_core.policies import OraclePlanner, run_episode
from safediff_core.sim.env import CameraConfig, DoorOpeningEnv, EnvConfig
from safediff_core.sim.robot_model import DECIMATED_MESHES, robot_urdf


def _body(urdf: str):
    client = p.connect(p.DIRECT)
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    return client, p.loadURDF(urdf, useFixedBase=True, physicsClientId=client)


def test_the_decimated_robot_has_the_full_ones_collision_shapes_and_dynamics_and_fewer_triangles(tmp_path):
    full_client, full = _body(robot_urdf("full", tmp_path))
    decimated_client, decimated = _body(robot_urdf("decimated", tmp_path))
    try:
        for link in range(-1, 7):
            assert p.getDynamicsInfo(full, link, physicsClientId=full_client) == p.getDynamicsInfo(
                decimated, link, physicsClientId=decimated_client
            )
            assert p.getCollisionShapeData(full, link, physicsClientId=full_client) == p.getCollisionShapeData(
                decimated, link, physicsClientId=decimated_client
            )
        meshes = {row[4].decode() for row in p.getVisualShapeData(decimated, physicsClientId=decimated_client)}
        assert all(m.startswith(str(DECIMATED_MESHES)) for m in meshes) and len(meshes) == 8
    finally:
        p.disconnect(full_client)
        p.disconnect(decimated_client)
    for mesh in DECIMATED_MESHES.glob("link_*.obj"):
        original = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "meshes" / mesh.name
        triangles = [line for line in mesh.read_text().splitlines() if line.startswith("f ")]
        assert 0 < len(triangles) < 0.25 * sum(line.startswith("f ") for line in original.read_text().splitlines())


def test_an_episode_with_either_robot_is_the_same_physics_and_almost_the_same_images():
    results = {}
    for meshes in ("full", "decimated"):
        env = DoorOpeningEnv(EnvConfig(camera=CameraConfig(robot_meshes=meshes)))
        try:
            results[meshes] = run_episode(env, OraclePlanner(), seed=11, door_id=4, record_frames=True)
        finally:
            env.close()
    assert results["full"].trace.equals(results["decimated"].trace)
    full, decimated = (np.asarray(results[m].frames, dtype=np.int16) for m in ("full", "decimated"))
    changed = np.abs(full - decimated).max(axis=3) > 0
    assert 0 < changed.mean() < 0.1, "a few edge pixels of the arm, never the scene"


def test_an_unknown_robot_is_one_line():
    with pytest.raises(ConfigError, match="robot_meshes must be one of"):
        CameraConfig(robot_meshes="wireframe")

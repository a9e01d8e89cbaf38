"""Meshcat scenes of an episode, saved as one self-contained HTML file (no server, no browser).

meshcat normally talks to a ZMQ server process; here a :class:`RecordingWindow` stands in for it and
keeps the scene tree in memory, exactly as the server would, so ``static_html()`` works headless.
Never call ``vis.wait()`` or ``vis.get_image()`` here: they wait for a browser that never comes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data

from safediff_core.sim.transforms import quat_to_matrix
from safediff_core.utils.atomic import write_text_atomic

_HTML = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head><body><div id="meshcat-pane"></div>
<script>{viewer_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script></body></html>
"""


class RecordingWindow:
    """A meshcat window that records commands into a scene tree instead of sending them."""

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        path = [part for part in data["path"].split("/") if part] if "path" in data else []
        packed = umsgpack.packb(data)
        kind = data["type"]
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            raise NotImplementedError("a recorded scene only grows")

    def get_scene(self, title: str = "safediff") -> str:
        import meshcat
        from meshcat.servers.tree import walk
        from meshcat.servers.zmqserver import create_command

        commands = []
        for node in walk(self.tree):
            for blob in (node.object, *node.properties, node.transform, node.animation):
                if blob is not None:
                    commands.append(create_command(blob))
        js_path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
        return _HTML.format(title=title, viewer_js=js_path.read_text(), commands="".join(commands))


@dataclass
class SceneRecorder:
    """Collects per-tick poses of robot, door and force arrows during an episode."""

    link_poses: list[list[np.ndarray]] = field(default_factory=list)
    door_pose: list[np.ndarray] = field(default_factory=list)
    handle_point: list[np.ndarray] = field(default_factory=list)
    forces: list[np.ndarray] = field(default_factory=list)
    tangents: list[np.ndarray] = field(default_factory=list)

    def capture(self, env) -> None:
        """Record the current state of ``env`` (a :class:`~safediff_core.sim.env.DoorOpeningEnv`)."""
        h = env.handles
        c = h.client
        poses = [_matrix(*p.getBasePositionAndOrientation(h.robot, physicsClientId=c))]
        for link in range(7):
            state = p.getLinkState(h.robot, link, computeForwardKinematics=1, physicsClientId=c)
            poses.append(_matrix(state[4], state[5]))
        self.link_poses.append(poses)
        panel = p.getLinkState(h.door, 0, computeForwardKinematics=1, physicsClientId=c)
        self.door_pose.append(_matrix(panel[4], panel[5]))
        angle = float(p.getJointState(h.door, 0, physicsClientId=c)[0])
        self.handle_point.append(env.arc.position(angle))
        self.forces.append(env.true_force)
        self.tangents.append(env.arc.tangent(angle))


def _matrix(pos, quat) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = quat_to_matrix(np.asarray(quat))
    m[:3, 3] = pos
    return m


def _arrow_transform(origin: np.ndarray, vector: np.ndarray, scale_n: float) -> tuple[np.ndarray, list[float]]:
    """Transform and scale that stretch a unit cylinder (three.js: along y) from ``origin`` by ``vector``."""
    norm = float(np.linalg.norm(vector))
    length = max(norm * scale_n, 1e-4)
    y = vector / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    m[:3, 3] = origin + 0.5 * length * y
    return m, [1.0, length, 1.0]


def _place_frame(target, recorder: SceneRecorder, frame: int, scale_m_per_n: float) -> None:
    """Set every moving object of ``frame`` on ``target`` (a visualizer or an animation frame)."""
    for i, m in enumerate(recorder.link_poses[frame]):
        target["robot"][f"link_{i}"].set_transform(m)
    target["door"].set_transform(recorder.door_pose[frame])
    force, tangent, point = recorder.forces[frame], recorder.tangents[frame], recorder.handle_point[frame]
    effective = float(force @ tangent) * tangent
    for name, vector in (("effective", effective), ("harmful", force - effective)):
        m, s = _arrow_transform(point, vector, scale_m_per_n)
        target[name].set_transform(m)
        if hasattr(target, "current_frame"):
            target[name].set_property("scale", "vector3", s)
        else:
            target[name].set_property("scale", s)


def _draw_handle(door, door_pose: np.ndarray, grasp_point: np.ndarray, thickness: float) -> None:
    """A lever handle on the door (its frame): a stem from the panel's face to the grasp point and a
    10 cm bar across it, so that the scene shows what the tool holds."""
    import meshcat.geometry as g

    local = np.linalg.solve(door_pose, np.append(grasp_point, 1.0))[:3]  # the grasp point, door frame
    dark = g.MeshPhongMaterial(color=0x30343A)
    face = np.sign(local[0]) * 0.5 * thickness
    stem = abs(local[0] - face)
    door["handle"]["stem"].set_object(g.Box([stem, 0.018, 0.018]), dark)
    door["handle"]["stem"].set_transform(_matrix([0.5 * (face + local[0]), local[1], local[2]], [0, 0, 0, 1]))
    door["handle"]["bar"].set_object(g.Box([0.022, 0.10, 0.022]), dark)
    door["handle"]["bar"].set_transform(_matrix(local, [0, 0, 0, 1]))


def _draw_arc(vis, arc) -> None:
    """The true handle arc over 0-60 degrees as a grey line."""
    import meshcat.geometry as g

    points = np.stack([arc.position(a) for a in np.linspace(0.0, np.radians(60.0), 61)]).T.astype(np.float32)
    vis["arc"].set_object(g.Line(g.PointsGeometry(points), g.LineBasicMaterial(color=0x888888, linewidth=2)))


def _place_plan(target, plan: np.ndarray) -> None:
    for i, state in enumerate(plan):
        target["plan"][f"s{i:02d}"].set_transform(_matrix(state[:3], [0, 0, 0, 1]))


def _write_scene(vis, path: Path, title: str) -> Path:
    """Write the recorded scene as self-contained HTML, atomically (temp name, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(path, vis.window.get_scene(title))


CAMERA_OFFSET_M = (-0.95, 0.95, 0.45)
"""Where an episode scene's camera starts, from the middle of the handle's arc (world frame, m): on
the robot's side of the door, off to the side of the handle, so the door's face, the handle, the arm
and the force arrows are in view (checked in headless Chromium by ``tests/integration/test_browser.py``)."""


def save_episode_scene(
    env,
    recorder: SceneRecorder,
    path: Path,
    planned_arc: np.ndarray | None = None,
    force_scale_m_per_n: float = 0.01,
    title: str = "safediff episode",
    camera_offset_m: tuple[float, float, float] = CAMERA_OFFSET_M,
) -> Path:
    """Write an animated meshcat scene of a recorded episode to ``path`` (self-contained HTML).

    Shows the iiwa14 meshes, the door panel, the true handle arc (grey), an optional planned path
    (blue), and at the handle the measured force split into its effective (green, along the arc)
    and harmful (red) parts, ``force_scale_m_per_n`` metres per newton.
    """
    import meshcat
    import meshcat.geometry as g
    from meshcat.animation import Animation

    spec = env.door_spec
    scale = env.params.scale
    vis = meshcat.Visualizer(window=RecordingWindow())
    # Meshcat's orbit controls look at the world origin, so the scene is shifted to put the middle of
    # the handle's arc there: the camera then frames the door and the handle and turns about them.
    focus = env.arc.position(0.5 * env.config.goal_angle)
    scene = vis["episode"]
    scene.set_transform(_matrix(-focus, [0, 0, 0, 1]))
    mesh_dir = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "meshes"
    grey = g.MeshPhongMaterial(color=0xB0B4BA)
    orange = g.MeshPhongMaterial(color=0xFF7A1A)
    for i in range(8):
        material = orange if i in (0, 7) else grey
        scene["robot"][f"link_{i}"].set_object(g.StlMeshGeometry.from_file(str(mesh_dir / f"link_{i}.stl")), material)
    panel_colour = int(255 * spec.panel_rgb[0]) << 16 | int(255 * spec.panel_rgb[1]) << 8 | int(255 * spec.panel_rgb[2])
    scene["door"]["panel"].set_object(
        g.Box([spec.thickness * scale, spec.width * scale, spec.height * scale]),
        g.MeshLambertMaterial(color=panel_colour),
    )
    scene["door"]["panel"].set_transform(
        _matrix([0.0, spec.side_sign * 0.5 * spec.width * scale, 0.5 * spec.height * scale], [0, 0, 0, 1])
    )
    _draw_handle(scene["door"], recorder.door_pose[0], env.arc.position(0.0), spec.thickness * scale)
    scene["floor"].set_object(g.Box([2.5, 2.5, 0.01]), g.MeshLambertMaterial(color=0x9A9EA6))
    scene["floor"].set_transform(_matrix([0.4, 0.0, -0.005], [0, 0, 0, 1]))
    _draw_arc(scene, env.arc)
    if planned_arc is not None:
        pts = np.asarray(planned_arc, dtype=np.float32)[:, :3].T
        scene["plan"].set_object(g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=0x1F6FEB, linewidth=2)))
    scene["effective"].set_object(g.Cylinder(1.0, 0.006), g.MeshLambertMaterial(color=0x2DA44E))
    scene["harmful"].set_object(g.Cylinder(1.0, 0.006), g.MeshLambertMaterial(color=0xD1242F))
    anim = Animation(default_framerate=env.config.control_hz)
    for frame in range(len(recorder.link_poses)):
        with anim.at_frame(vis, frame) as f:
            _place_frame(f["episode"], recorder, frame, force_scale_m_per_n)
    _place_frame(scene, recorder, 0, force_scale_m_per_n)  # the still scene before the animation plays
    vis.set_animation(anim, play=True, repetitions=0)
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_property("visible", False)
    _place_camera(vis, camera_offset_m)
    return _write_scene(vis, path, title)


def _place_camera(vis, offset_m: tuple[float, float, float]) -> None:
    """Put the camera at ``offset_m`` (world frame, z up) from the world origin it looks at. Meshcat's
    camera sits in a y-up frame (three.js), whose (x, y, z) is the world's (x, z, -y)."""
    dx, dy, dz = offset_m
    vis["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])


DENOISING_CAMERA_OFFSET_M = (-0.12, -0.3, 0.22)
"""Where the denoising scene's camera starts, from the tool (world frame, m): close enough that the
plan's 16 states, about 10 cm of arc, fill the view."""


def save_denoising_scene(
    arc, tool_position: np.ndarray, intermediates: list[np.ndarray], path: Path, title: str = "DDIM denoising"
) -> Path:
    """Animate DDIM denoising in 3-D: one frame per sampler step, the plan (blue points) settling onto
    the true handle arc (grey) ahead of the tool (orange), as a self-contained HTML scene.

    ``intermediates`` are world-frame plans, (L, 7) each, from pure noise to the final sample.
    """
    import meshcat
    import meshcat.geometry as g
    from meshcat.animation import Animation

    vis = meshcat.Visualizer(window=RecordingWindow())
    # Meshcat's orbit controls look at the world origin, so the scene is shifted to put the tool there:
    # the camera then frames the plan and turns about it.
    scene = vis["denoising"]
    scene.set_transform(_matrix(-np.asarray(tool_position, dtype=float), [0, 0, 0, 1]))
    _draw_arc(scene, arc)
    scene["tool"].set_object(g.Sphere(0.012), g.MeshLambertMaterial(color=0xFF7A1A))
    scene["tool"].set_transform(_matrix(tool_position, [0, 0, 0, 1]))
    horizon = len(intermediates[0])
    for i in range(horizon):
        shade = int(0x1F + (0xC0 - 0x1F) * i / max(horizon - 1, 1))
        scene["plan"][f"s{i:02d}"].set_object(g.Sphere(0.006), g.MeshLambertMaterial(color=shade << 8 | 0xEB))
    anim = Animation(default_framerate=2)
    for frame, plan in enumerate(intermediates):
        with anim.at_frame(vis, frame) as f:
            _place_plan(f["denoising"], plan)
    _place_plan(scene, intermediates[0])  # the still scene before the animation plays
    vis.set_animation(anim, play=True, repetitions=0)
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_property("visible", False)
    _place_camera(vis, DENOISING_CAMERA_OFFSET_M)
    return _write_scene(vis, path, title)

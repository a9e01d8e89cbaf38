"""Write the camera's iiwa14 meshes: pybullet_data's visual meshes decimated to a fifth of their triangles.

The environment's camera renders the robot with PyBullet's CPU tiny renderer at 64x64, where its cost
grows with the triangles drawn (the iiwa's eight visual meshes hold about 14,800, the door a few dozen).
A fifth of them leaves the 64x64 image almost unchanged (``benchmarks/results/render_cost.md`` measures
both the cost and the pixels that change). Physics never sees these meshes: the collision meshes and
inertias stay pybullet_data's (``safediff_core.sim.robot_model``).

A tool for maintainers, not run by the project: it needs ``fast-simplification`` (``pip install
fast-simplification``), and its output is committed under ``safediff_core/sim/assets/iiwa_decimated/``::

    python scripts/decimate_robot_meshes.py
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np
import pybullet_data

SOURCE = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "meshes"
OUT = Path(__file__).parents[1] / "safediff_core" / "sim" / "assets" / "iiwa_decimated"


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of an OBJ file (polygons fanned into triangles)."""
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            corners = [int(token.split("/")[0]) - 1 for token in line.split()[1:]]
            faces += [[corners[0], corners[k], corners[k + 1]] for k in range(1, len(corners) - 1)]
    return np.asarray(vertices), np.asarray(faces)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (the smooth shading the original meshes carry)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    face_normals = np.cross(b - a, c - a)
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray, material: str) -> None:
    normals = vertex_normals(vertices, faces)
    lines = [f"# decimated from pybullet_data's kuka_iiwa/meshes/{path.name} (scripts/decimate_robot_meshes.py)"]
    lines += [f"mtllib {material}", "usemtl None"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in normals]
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    import fast_simplification

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reduction", type=float, default=0.8, help="share of each mesh's triangles removed")
    args = parser.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    for source in sorted(SOURCE.glob("link_*.obj")):
        vertices, faces = read_obj(source)
        simple_v, simple_f = fast_simplification.simplify(
            vertices.astype(np.float32), faces.astype(np.int32), target_reduction=args.reduction
        )
        material = source.with_suffix(".mtl").name
        write_obj(OUT / source.name, simple_v.astype(np.float64), simple_f, material)
        shutil.copyfile(source.with_suffix(".mtl"), OUT / material)
        print(f"{source.name}: {len(faces)} -> {len(simple_f)} triangles")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

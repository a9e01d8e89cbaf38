"""Pictures of the door catalogue: every door rendered by the environment's own camera."""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np

from safediff_core.sim.doors import CATALOGUE
from safediff_core.sim.env import CameraConfig, DoorOpeningEnv, EnvConfig
from safediff_core.sim.randomization import EpisodeParams


def render_catalogue(size: int = 96, scale: float = 0.9) -> dict[int, np.ndarray]:
    """One image per door at a fixed scale, no offset, mid light: what tells the doors apart."""
    env = DoorOpeningEnv(EnvConfig(camera=CameraConfig(width=size, height=size)))
    images = {}
    try:
        base = EpisodeParams(0, scale, (0.0, 0.0, 0.0), 5.0, 5.0, 3000.0, 100.0, 0.5, (), (), (), ())
        for spec in CATALOGUE:
            obs, _ = env.reset(seed=0, options={"params": dataclasses.replace(base, door_id=spec.door_id)})
            images[spec.door_id] = obs["image"]
    finally:
        env.close()
    return images


def plot_gallery(images: dict[int, np.ndarray], columns: int = 12) -> plt.Figure:
    """Seen doors first, then the unseen ones from a row of their own (red titles), each titled just
    above its image with its id and handle radius at scale 0.9."""
    seen = sorted((s for s in CATALOGUE if s.seen), key=lambda s: s.door_id)
    unseen = sorted((s for s in CATALOGUE if not s.seen), key=lambda s: s.door_id)
    seen_rows = int(np.ceil(len(seen) / columns))
    rows = seen_rows + int(np.ceil(len(unseen) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(1.25 * columns, 1.6 * rows))
    for ax in axes.ravel():
        ax.axis("off")
    placed = [*zip(axes[:seen_rows].ravel(), seen, strict=False), *zip(axes[seen_rows:].ravel(), unseen, strict=False)]
    for ax, spec in placed:
        ax.imshow(images[spec.door_id], interpolation="nearest")
        colour = "black" if spec.seen else "#d1242f"
        ax.set_title(f"{spec.door_id} r={spec.radius(0.9):.2f}", fontsize=7, color=colour, pad=2)
    fig.suptitle(
        f"The {len(CATALOGUE)} doors: {len(seen)} seen (black), {len(unseen)} unseen (red, from a row of their own); "
        "r = handle radius (m) at scale 0.9",
        fontsize=10,
    )
    fig.tight_layout(h_pad=1.2)
    return fig

"""Matplotlib figures used by the notebooks; each returns the figure, the caller shows or saves it."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from safediff_core.sim.arc import DoorArc
from safediff_core.task.methods import METHOD_LABELS
from safediff_core.utils.atomic import atomic_path
from safediff_core.utils.provenance import write_provenance

HARMFUL_COLOUR = "#d1242f"
EFFECTIVE_COLOUR = "#2da44e"
DOOR_ANGLE_STYLE = {"color": "0.5", "ls": ":"}


TRACE_COLUMNS_PER_ROW = 4
"""At most this many traces side by side; more wrap onto further rows (a row of eight is 4,000 px wide)."""


def plot_force_traces(traces: dict[str, pd.DataFrame], limit_n: float = 20.0) -> plt.Figure:
    """Harmful (upper panel) and effective force (lower panel) over time for each labelled trace, in a
    grid of at most :data:`TRACE_COLUMNS_PER_ROW` traces per row, every panel on shared axes. A label
    that is a method's key is titled with the method's name."""
    cols = min(len(traces), TRACE_COLUMNS_PER_ROW)
    rows = -(-len(traces) // cols)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(4.2 * cols, 5.0 * rows), sharex=True, sharey="row", squeeze=False)
    for i, (label, trace) in enumerate(traces.items()):
        row, col = divmod(i, cols)
        top, bottom = axes[2 * row, col], axes[2 * row + 1, col]
        top.plot(trace["t"], trace["harmful_force"], color=HARMFUL_COLOUR, label="harmful")
        top.axhline(limit_n, color="k", ls="--", lw=0.8, label=f"{limit_n:g} N limit")
        top.set_title(METHOD_LABELS.get(label, label))
        bottom.plot(trace["t"], trace["effective_force"], color=EFFECTIVE_COLOUR, label="effective")
        twin = bottom.twinx()
        twin.plot(trace["t"], trace["door_angle_deg"], **DOOR_ANGLE_STYLE)
        twin.set_ylim(0, 50)
        if col == cols - 1 or i == len(traces) - 1:
            twin.set_ylabel("door angle (deg)")
        else:
            twin.set_yticklabels([])
        bottom.set_xlabel("time (s)")
        if col == 0:
            top.set_ylabel("harmful force (N)")
            bottom.set_ylabel("effective force (N)")
    for i in range(len(traces), rows * cols):
        row, col = divmod(i, cols)
        axes[2 * row, col].set_visible(False)
        axes[2 * row + 1, col].set_visible(False)
    axes[0, 0].legend(loc="upper left", fontsize=8)
    angle_line = Line2D([], [], **DOOR_ANGLE_STYLE)  # on the twin axes: the legend needs its handle
    axes[1, 0].legend(
        [*axes[1, 0].get_lines(), angle_line], ["effective", "door angle (right axis)"], loc="upper left", fontsize=8
    )
    fig.tight_layout()
    return fig


def plot_force_decomposition(
    arc: DoorArc,
    trace: pd.DataFrame,
    planned: np.ndarray | None = None,
    every: int = 4,
    scale_m_per_n: float = 0.002,
    exaggerate: float = 1.0,
) -> plt.Figure:
    """Top view in the spirit of the paper's Fig. 1: the handle's arc, the planned path and, at the
    handle, the measured force split into its effective (along the arc) and harmful parts.

    ``exaggerate``: the planned states' distance from the arc drawn that many times larger (radially
    about the hinge), since a plan error of a centimetre that makes 30 N is invisible at a door's scale.
    An arrow's length is a force (``scale_m_per_n``, with a 10 N key in the corner), not a distance:
    at the arm's ~3000 N/m and an exaggeration near 10 a harmful arrow would otherwise end on the drawn
    plan, as if it pointed at a place."""
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    angles = np.radians(np.linspace(-5, 55, 200))
    pts = np.stack([arc.position(a) for a in angles])
    ax.plot(pts[:, 0], pts[:, 1], color="0.6", lw=2, label="true handle arc")
    ax.plot(*arc.hinge[:2], "ks", label="hinge")
    if planned is not None:
        radial = planned[:, :2] - arc.hinge[:2]
        distance = np.linalg.norm(radial, axis=1, keepdims=True)
        drawn = arc.hinge[:2] + radial / distance * (arc.radius + exaggerate * (distance - arc.radius))
        label = "planned states" + (f" (distance from the arc x{exaggerate:g})" if exaggerate != 1.0 else "")
        ax.plot(drawn[:, 0], drawn[:, 1], color="#1f6feb", lw=1.5, ls="--", label=label)
    for _, row in trace.iloc[::every].iterrows():
        angle = np.radians(row["door_angle_deg"])
        point, tangent = arc.position(angle), arc.tangent(angle)
        force = np.array([row["force_x"], row["force_y"], row["force_z"]])
        effective = (force @ tangent) * tangent
        harmful = force - effective
        for vec, colour in ((effective, EFFECTIVE_COLOUR), (harmful, HARMFUL_COLOUR)):
            ax.arrow(
                point[0],
                point[1],
                scale_m_per_n * vec[0],
                scale_m_per_n * vec[1],
                color=colour,
                width=0.002,
                head_width=0.012,
                length_includes_head=True,
            )
    ax.plot([], [], color=EFFECTIVE_COLOUR, lw=3, label="effective force")
    ax.plot([], [], color=HARMFUL_COLOUR, lw=3, label="harmful force")
    ax.set_aspect("equal")
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    key = (x0 + 0.06 * (x1 - x0), y0 + 0.06 * (y1 - y0))
    ax.arrow(*key, scale_m_per_n * 10.0, 0.0, color="0.2", width=0.002, head_width=0.012, length_includes_head=True)
    ax.annotate("10 N", key, xytext=(0, 6), textcoords="offset points", fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"top view; force arrows {scale_m_per_n * 1000:g} mm per N", fontsize=10)
    fig.tight_layout()
    return fig


def plot_camera_frames(frames: list[np.ndarray], titles: list[str] | None = None) -> plt.Figure:
    """A row of camera images (what the learned planners see)."""
    fig, axes = plt.subplots(1, len(frames), figsize=(2.4 * len(frames), 2.6), squeeze=False)
    for i, frame in enumerate(frames):
        axes[0, i].imshow(frame, interpolation="nearest")
        axes[0, i].axis("off")
        if titles:
            axes[0, i].set_title(titles[i], fontsize=9)
    fig.tight_layout()
    return fig


def save_figure(
    fig: plt.Figure,
    path: Path,
    *,
    profile: str,
    seed: int,
    wall_time_s: float,
    produced_by: str,
    alt: str | None = None,
    **extra,
) -> Path:
    """Save ``fig`` as PNG with a provenance JSON beside it (same stem), cropped to everything drawn
    (a tight bounding box: colour bars and outer axis labels are not clipped).

    ``alt``: what the figure shows, in words, for a reader who cannot see it; kept in the PNG (its
    ``Description`` text) and in the provenance, where the course site reads it as the image's alt text."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight", metadata={"Description": alt} if alt else None)
    described = {"alt": alt} if alt else {}
    write_provenance(
        path.with_suffix(".json"),
        profile=profile,
        seed=seed,
        wall_time_s=wall_time_s,
        produced_by=produced_by,
        figure=path.name,
        **described,
        **extra,
    )
    return path

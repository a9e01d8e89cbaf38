"""Why the behaviour-cloned planners do not learn force-aware correction: measurements on the data.

**The force probe.** Tactile calibration is learnable from demonstrations only if the force history
says something about where the safe states are that the rest of the observation does not. We fit a
linear probe (ridge regression on standardised features) from the observation to the first label's
offset from the tool, ``y = label[0, :3] - tool`` (mm), on training episodes, and score it on held-out
episodes (split by episode, so no near-duplicate window leaks):

    R^2 = 1 - sum (y - y_hat)^2 / sum (y - mean(y))^2,

once from the robot state alone and once from the state and the force history. The offset is split
in the arc's frame at the label (tangent ``t`` from the label's first two states, radial
``r = z x t``, vertical ``z``): the tangential part is the forward step, the radial and vertical parts
are the *correction* a planner must make, which only they reveal. The gain in R^2 is what the force
adds; a gain near zero means the demonstrations give a planner no reason to read it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from safediff_core.utils.measurement import write_measurement

if TYPE_CHECKING:
    from safediff_core.policies.planners import ArcFollowerConfig
    from safediff_core.policies.reactive import ReliefLaw
    from safediff_core.sim.env import EnvConfig


@dataclass(frozen=True)
class Offsets:
    """Per-tick arrays of a split: robot state (N, 27), force history (N, K, 3), the first label's offset
    from the tool in the arc's frame (N, 3: tangential, radial, vertical; m), the executed perturbation
    offset (N, 3, world; m) and the episode of each tick."""

    states: np.ndarray
    force_histories: np.ndarray
    label_offsets: np.ndarray
    perturbations: np.ndarray
    episodes: np.ndarray
    radial: np.ndarray
    """(N, 3) horizontal unit vector across the arc at each label."""


def _offsets(states, force_histories, labels, perturbations, episodes) -> Offsets:
    states = np.concatenate(states).astype(np.float64)
    labels = np.concatenate(labels).astype(np.float64)
    return Offsets(
        states=states,
        force_histories=np.concatenate(force_histories).astype(np.float64),
        label_offsets=in_arc_frame(labels[:, 0, :3] - states[:, :3], labels),
        perturbations=np.concatenate(perturbations).astype(np.float64),
        episodes=np.concatenate(episodes),
        radial=arc_frame(labels)[1],
    )


def demonstration_offsets(
    env_config: EnvConfig,
    episodes: int,
    seed: int = 0,
    expert: ArcFollowerConfig | None = None,
    demonstrator: str = "oracle",
    law: ReliefLaw | None = None,
) -> Offsets:
    """Record ``episodes`` demonstrations of the ``train`` scenarios in ``env_config`` (in this process;
    the images are not needed, so a tiny camera keeps it fast) by ``demonstrator``
    (``policies.demonstrators.DEMONSTRATORS``; ``law``: another relief law for it) with ``expert``'s schedule
    (default: the paper's arm's) and return their offsets."""
    from safediff_core.data.demonstrator import record_demonstration
    from safediff_core.policies.demonstrators import labeller
    from safediff_core.policies.planners import ArcFollowerConfig
    from safediff_core.sim.env import CameraConfig, DoorOpeningEnv
    from safediff_core.task.scenarios import scenario_set

    env = DoorOpeningEnv(dataclasses.replace(env_config, camera=CameraConfig(width=8, height=8)))
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("states", "force_histories", "labels", "offsets", "ep")}
    try:
        for scenario in scenario_set("train", episodes, seed):
            labels_by = labeller(demonstrator, expert or ArcFollowerConfig(), law=law)
            demo = record_demonstration(
                env, seed=scenario.seed, door_id=scenario.door_id, expert=expert, demonstrator=labels_by
            )
            for key in ("states", "force_histories", "labels", "offsets"):
                parts[key].append(getattr(demo, key))
            parts["ep"].append(np.full(demo.length, scenario.index))
    finally:
        env.close()
    return _offsets(parts["states"], parts["force_histories"], parts["labels"], parts["offsets"], parts["ep"])


def arc_frame(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent and radial directions (N, 3 each) of the arc at each label (N, L, 7): the tangent
    from the label's first two states, horizontal; radial ``z x t``."""
    step = labels[:, 1, :2] - labels[:, 0, :2]
    tangent = np.zeros((len(step), 3))
    tangent[:, :2] = step / np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-9)
    return tangent, np.cross([0.0, 0.0, 1.0], tangent)


def in_arc_frame(vectors: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """World vectors (N, 3) as (tangential, radial, vertical) components at each label (N, L, 7)."""
    tangent, radial = arc_frame(labels)
    return np.stack([(vectors * tangent).sum(1), (vectors * radial).sum(1), vectors[:, 2]], axis=1)


def ridge_r2(
    x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, y_test: np.ndarray, ridge: float = 1e-3
) -> np.ndarray:
    """Held-out R^2 of each output column of a ridge regression on standardised features (with intercept)."""
    mean, scale = x_train.mean(axis=0), x_train.std(axis=0)
    scale[scale < 1e-12] = 1.0
    a_train = np.hstack([(x_train - mean) / scale, np.ones((len(x_train), 1))])
    a_test = np.hstack([(x_test - mean) / scale, np.ones((len(x_test), 1))])
    penalty = ridge * len(a_train) * np.eye(a_train.shape[1])
    penalty[-1, -1] = 0.0  # the intercept is not shrunk
    weights = np.linalg.solve(a_train.T @ a_train + penalty, a_train.T @ y_train)
    residual = ((y_test - a_test @ weights) ** 2).sum(axis=0)
    total = ((y_test - y_test.mean(axis=0)) ** 2).sum(axis=0)
    return 1.0 - residual / np.maximum(total, 1e-300)


def force_probe(data: Offsets, test_fraction: float = 0.2, seed: int = 0) -> pd.DataFrame:
    """The probe's held-out R^2 per component of ``label[0] - tool`` (tangential, radial, vertical) from
    the state, and from the state and the force history; one row per feature set, with the components'
    spread (mm). A ``test_fraction`` of the episodes, drawn with ``seed``, is held out."""
    ids = np.unique(data.episodes)
    rng = np.random.default_rng(seed)
    held_out = rng.choice(ids, size=max(1, int(round(test_fraction * len(ids)))), replace=False)
    test = np.isin(data.episodes, held_out)
    force = data.force_histories.reshape(len(data.states), -1)
    features = {"state": data.states, "state + force history": np.hstack([data.states, force])}
    y = 1e3 * data.label_offsets
    rows = []
    for name, x in features.items():
        r2 = ridge_r2(x[~test], y[~test], x[test], y[test])
        rows.append({"features": name, "R2_tangential": r2[0], "R2_radial": r2[1], "R2_vertical": r2[2]})
    table = pd.DataFrame(rows)
    for axis, sd in zip(("tangential", "radial", "vertical"), y.std(axis=0), strict=True):
        table[f"sd_{axis}_mm"] = sd
    table["held_out_ticks"] = int(test.sum())
    return table


def offset_correlations(data: Offsets) -> dict[str, float]:
    """How the first label's offset from the tool relates to the executed perturbation and to the latest
    force reading, across the arc (radial component, Pearson correlation over all ticks)."""
    y = data.label_offsets[:, 1]
    p = (data.perturbations * data.radial).sum(1)
    f = (data.force_histories[:, -1] * data.radial).sum(1)
    return {
        "corr(radial label offset, radial perturbation)": float(np.corrcoef(y, p)[0, 1]),
        "corr(radial label offset, radial latest force)": float(np.corrcoef(y, f)[0, 1]),
        "radial label offset sd (mm)": float(1e3 * y.std()),
        "radial perturbation sd (mm)": float(1e3 * p.std()),
    }


def label_force_slopes(data: Offsets) -> dict[str, float]:
    """Least-squares slope (mm/N) of the first label's offset from the tool on the latest force reading,
    across the arc (radial) and vertically: what the demonstrations teach a planner to do per newton it
    feels. Compare with ``studies.force_use``'s references (the grasp's give ``1 / K_grasp`` and the
    series compliance ``1 / K_series`` that undoing a plan error needs)."""
    force = data.force_histories[:, -1]
    out = {}
    for name, column, f in (
        ("radial", 1, (force * data.radial).sum(1)),
        ("vertical", 2, force[:, 2]),
    ):
        y = 1e3 * data.label_offsets[:, column]
        fc = f - f.mean()
        out[f"{name}_mm_per_n"] = float((fc * (y - y.mean())).sum() / max((fc**2).sum(), 1e-300))
    return out


def grasp_probe(episodes: int = 200, seed: int = 0) -> dict:
    """The force probe and the offset correlations for the rigid and the compliant grasp, on the same
    ``train`` scenarios of the main simulator (what ``benchmarks/diagnosis.py`` records)."""
    from safediff_core.task.splits import get_split

    base = get_split("train").env_config(render=False)
    grasps = {"rigid (point constraint)": None, f"compliant ({base.grasp_stiffness:g} N/m)": base.grasp_stiffness}
    out = {"episodes": episodes, "seed": seed, "grasps": {}}
    for name, stiffness in grasps.items():
        data = demonstration_offsets(dataclasses.replace(base, grasp_stiffness=stiffness), episodes, seed)
        out["grasps"][name] = {
            "probe": force_probe(data, seed=seed).to_dict(orient="records"),
            "correlations": offset_correlations(data),
        }
    return out


def arm_label_slopes(arms: tuple[float, ...], episodes: int = 200, seed: int = 0) -> dict:
    """:func:`label_force_slopes` of demonstrations on arms of each mean stiffness in ``arms`` (N/m, the
    demonstrator with that arm's lead schedule), beside the two references: the grasp's give
    ``1 / K_grasp`` and the series compliance ``1 / K_s`` that undoing a plan error needs."""
    from safediff_core.policies.planners import ArcFollowerConfig, schedule_for_arm_stiffness
    from safediff_core.sim.stiffness import GRASP_STIFFNESS, series_stiffness
    from safediff_core.task.splits import get_split

    base = get_split("train").env_config(render=False)
    rows = []
    for arm in arms:
        expert = schedule_for_arm_stiffness(ArcFollowerConfig(), arm)
        slopes = label_force_slopes(demonstration_offsets(base.with_arm_stiffness(arm), episodes, seed, expert))
        references = {"grasp_mm_per_n": 1e3 / GRASP_STIFFNESS, "series_mm_per_n": 1e3 / series_stiffness(arm)}
        rows.append({"arm": arm} | slopes | references)
    return {"episodes": episodes, "seed": seed, "arms": rows}


def arm_label_slopes_markdown(record: dict) -> str:
    """The per-arm label slopes as a markdown table."""
    figures = record["figures"]
    lines = [
        f"# What the labels teach per newton, by arm ({figures['episodes']} demonstrations, seed "
        f"{figures['seed']}, commit {record['git_commit'][:10]})",
        "",
        "Least-squares slope of the first label's offset from the tool on the latest force reading "
        "(`studies.diagnosis.label_force_slopes`), against the grasp's give 1/K_grasp and the series "
        "compliance 1/K_s that undoing a plan error seen as force needs.",
        "",
        "| arm (N/m) | radial mm/N | vertical mm/N | 1/K_grasp mm/N | 1/K_s mm/N |",
        "|---|---|---|---|---|",
    ]
    for r in figures["arms"]:
        lines.append(
            f"| {r['arm']:g} | {r['radial_mm_per_n']:.3f} | {r['vertical_mm_per_n']:.3f} | "
            f"{r['grasp_mm_per_n']:.3f} | {r['series_mm_per_n']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def grasp_probe_markdown(record: dict) -> str:
    """The probe record as a markdown table (one row per grasp and feature set)."""
    figures = record["figures"]
    lines = [
        f"# Force probe: what the force history says about the safe states ({figures['episodes']} demonstrations, "
        f"seed {figures['seed']}, commit {record['git_commit'][:10]})",
        "",
        "Held-out R^2 of a linear probe for `label[0] - tool` (tangential / radial / vertical), from the robot state",
        "alone and with the force history; the spread of each component; the correlation of the radial offset with",
        "the executed perturbation and with the latest force.",
        "",
        "| grasp | features | R2 tangential | R2 radial | R2 vertical | sd (mm) t / r / v "
        "| corr(radial, perturbation) | corr(radial, force) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for grasp, result in figures["grasps"].items():
        c = result["correlations"]
        for row in result["probe"]:
            spread = f"{row['sd_tangential_mm']:.2f} / {row['sd_radial_mm']:.2f} / {row['sd_vertical_mm']:.2f}"
            lines.append(
                f"| {grasp} | {row['features']} | {row['R2_tangential']:.3f} | {row['R2_radial']:.3f} | "
                f"{row['R2_vertical']:.3f} | {spread} | {c['corr(radial label offset, radial perturbation)']:.2f} | "
                f"{c['corr(radial label offset, radial latest force)']:.2f} |"
            )
    return "\n".join(lines) + "\n"


def main(out: Path, *, episodes: int = 200, seed: int = 0, arms: Sequence[float] | None = None) -> str:
    """``benchmarks/diagnosis.py``: the grasp probe of the demonstrations (:func:`grasp_probe`) as the record
    ``out``, or with ``arms`` the labels' slopes on each arm (:func:`arm_label_slopes`) as ``<stem>_arms.json``;
    the markdown beside the record is returned."""
    if arms:
        out = out.with_name(out.stem + "_arms.json")
        write_measurement(out, lambda: arm_label_slopes(tuple(arms), episodes, seed), arm_label_slopes_markdown)
    else:
        write_measurement(out, lambda: grasp_probe(episodes, seed), grasp_probe_markdown)
    return Path(out).with_suffix(".md").read_text()

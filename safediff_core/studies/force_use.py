"""How much does a learned plan move with the force it is shown? "Uses its force" as a number.

Along a closed-loop episode of the planner itself, every plan is made three times from the same
observation and the same start noise: once as measured, once with ``delta_n`` newtons added to every
reading of the force history across the arc (radial, horizontal), once added vertically. The shift
of the first planned state along the same axis, per newton, is the plan's **force sensitivity**
(mm/N, signed):

    s = ((x_0(F + dF u) - x_0(F)) . u) / dF.

Two references put it in scale. The grasp (stiffness ``K_grasp``) gives way by ``1 / K_grasp`` per
newton, which is all the demonstrations' labels teach (``studies.diagnosis.label_force_slopes``).
Undoing a plan error seen as force needs the whole series compliance of arm and grasp, ``1 / K_series
= 1 / K_arm + 1 / K_grasp``, with the opposite sign (a target pressed into the handle reads as force
towards it; the fix moves away). A planner that ignores its force has ``s`` near 0; one that calibrates
its plan on it has ``s`` near ``-1 / K_series``.

A constant shift is not what a push looks like. :func:`lean_signatures` gives the profiles a lean on
the arm leaves in the window (a rise over the readings it is held for, then, once it ends, the newest
reading back at zero); the probe can add ``dF`` times such a profile across the arc instead, so a
planner's answer to the lean's own signature is measured beside its answer to a constant shift.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from safediff_core.policies.learned import LearnedPlanner, plan_batch
from safediff_core.policies.planners import PlannerContext
from safediff_core.sim.disturbance import DisturbanceConfig
from safediff_core.utils.threads import torch_threads


@dataclass(frozen=True)
class ComplianceReferences:
    """The two scales of a force sensitivity (mm/N) for a controller and grasp stiffness (N/m)."""

    arm_n_m: float
    grasp_n_m: float

    @property
    def grasp_mm_per_n(self) -> float:
        return 1e3 / self.grasp_n_m

    @property
    def series_mm_per_n(self) -> float:
        return 1e3 * (1.0 / self.arm_n_m + 1.0 / self.grasp_n_m)


def lean_signatures(history: int, control_hz: int, lean: DisturbanceConfig) -> dict[str, np.ndarray]:
    """The force-window profiles (``history`` readings, oldest first, peak 1) of a square lean held for
    ``lean.duration_s``: ``lean_held``, its readings while it still acts (a rise over the newest
    ``duration_s * control_hz`` readings), and ``lean_released``, one tick after it ends (the same
    readings one tick older, the newest back at zero: the rise, then the decay)."""
    held = max(1, min(history - 1, round(lean.duration_s * control_hz)))
    rise, decay = np.zeros(history), np.zeros(history)
    rise[history - held :] = 1.0
    decay[history - held - 1 : history - 1] = 1.0
    return {"lean_held": rise, "lean_released": decay}


class SensitivityProbe(LearnedPlanner):
    """A :class:`LearnedPlanner` that plans as evaluated and records, at every plan, the first state's
    shift per newton of force added radially and vertically to every reading, and radially along each
    of ``profiles`` (name -> weights per reading, oldest first; ``sensitivities``: rows in mm/N keyed
    ``radial``, ``vertical`` and ``radial_<name>``)."""

    def __init__(
        self, base: LearnedPlanner, delta_n: float = 5.0, profiles: Mapping[str, np.ndarray] | None = None
    ) -> None:
        super().__init__(base.model, base.normalizer, base.sample_steps, base.ensemble_decay)
        self.delta_n = delta_n
        self.profiles = {name: np.asarray(w, dtype=np.float64) for name, w in (profiles or {}).items()}
        self.sensitivities: list[dict[str, float]] = []
        self._context: PlannerContext | None = None

    def reset(self, context: PlannerContext) -> None:
        super().reset(context)
        self._context = context

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        arc = self._context.arc
        tangent = arc.tangent(self._context.door_angle())
        return np.cross([0.0, 0.0, 1.0], tangent), np.array([0.0, 0.0, 1.0])

    def plan(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        plan = plan_batch([self], [obs])[0]
        radial, vertical = self._axes()
        history = len(obs["force_history"])
        probes = {"radial": (radial, np.ones(history)), "vertical": (vertical, np.ones(history))}
        probes |= {f"radial_{name}": (radial, weights) for name, weights in self.profiles.items()}
        row = {}
        for name, (axis, weights) in probes.items():
            added = (self.delta_n * weights[:, None] * axis[None, :]).astype(np.float32)
            shifted = plan_batch([self], [{**obs, "force_history": obs["force_history"] + added}])[0]
            row[name] = 1e3 * float((shifted[0, :3] - plan[0, :3]) @ axis) / self.delta_n
        self.sensitivities.append(row)
        return plan


def force_sensitivity(
    checkpoint: Path,
    split: str = "test_unseen",
    episodes: int = 8,
    seed: int = 0,
    execute: int = 1,
    delta_n: float = 5.0,
    profiles: Mapping[str, np.ndarray] | None = None,
) -> dict:
    """The force sensitivity of ``checkpoint``'s planner along its own closed-loop episodes on
    ``episodes`` scenarios of ``split`` (base ``seed``): the median and the quartiles per axis (mm/N),
    and per profile of ``profiles`` (:class:`SensitivityProbe`), beside the compliance references of the
    split's environment."""
    from safediff_core.policies import run_episode
    from safediff_core.sim.env import DoorOpeningEnv
    from safediff_core.task.scenarios import scenario_set
    from safediff_core.task.splits import get_split

    if get_split(split).domain == "real_proxy":
        raise ValueError("force_sensitivity runs on the main simulator's splits")
    base = LearnedPlanner.from_checkpoint(Path(checkpoint))
    env_config = get_split(split).env_config()
    env = DoorOpeningEnv(env_config)
    probe = SensitivityProbe(base, delta_n, profiles)
    try:
        with torch_threads(2):
            for scenario in scenario_set(split, episodes, seed):
                run_episode(env, probe, seed=scenario.seed, door_id=scenario.door_id, execute=execute)
    finally:
        env.close()
    values = pd.DataFrame(probe.sensitivities)
    references = ComplianceReferences(env_config.randomization.ee_stiffness[0], env_config.grasp_stiffness)
    out: dict = {"plans": len(values), "delta_n": delta_n, "execute": execute}
    for column in values.columns:
        q1, median, q3 = np.percentile(values[column], [25, 50, 75])
        out[column] = {"median_mm_per_n": float(median), "q1": float(q1), "q3": float(q3)}
    if probe.profiles:
        out["profiles"] = {name: weights.tolist() for name, weights in probe.profiles.items()}
    out["grasp_give_mm_per_n"] = references.grasp_mm_per_n
    out["series_compliance_mm_per_n"] = references.series_mm_per_n
    return out


def force_use_reading(scores: Mapping[str, Mapping[str, float]], sensitivity: Mapping, slopes: Mapping) -> str:
    """A generated reading of the three measurements: ``scores`` maps ``safediff``, ``safediff_v`` and
    the ablated keys ``safediff:mean`` / ``safediff:other`` to metrics (``SuR``, ``AHF``);
    ``sensitivity`` is :func:`force_sensitivity`'s record and ``slopes`` ``label_force_slopes``'s."""
    vt, v = scores["safediff"], scores["safediff_v"]
    ablated = {k.split(":")[1]: s for k, s in scores.items() if k.startswith("safediff:")}
    moved = max(abs(vt["AHF"] - s["AHF"]) for s in ablated.values()) if ablated else float("nan")
    radial = sensitivity["radial"]["median_mm_per_n"]
    lines = [
        f"- **Ablation.** V+T {vt['SuR']:.0f}% / {vt['AHF']:.2f} N, V {v['SuR']:.0f}% / {v['AHF']:.2f} N; with its "
        "force replaced "
        + ", ".join(f"by the {k} {s['SuR']:.0f}% / {s['AHF']:.2f} N" for k, s in ablated.items())
        + f": the force input moves V+T's AHF by at most {moved:.2f} N.",
        f"- **Sensitivity.** Its first planned state moves {radial:+.3f} mm per N across the arc and "
        f"{sensitivity['vertical']['median_mm_per_n']:+.3f} mm/N vertically; undoing a plan error seen as force "
        f"would take -{sensitivity['series_compliance_mm_per_n']:.2f} mm/N, the grasp gives "
        f"{sensitivity['grasp_give_mm_per_n']:.2f} mm/N.",
        f"- **Labels.** The demonstrations' first label moves {slopes['radial_mm_per_n']:+.3f} mm/N radially and "
        f"{slopes['vertical_mm_per_n']:+.3f} mm/N vertically with the force, nearer "
        + (
            "the grasp's give than the correction of a plan error: that is all they teach a planner to do."
            if abs(abs(slopes["radial_mm_per_n"]) - sensitivity["grasp_give_mm_per_n"])
            < abs(abs(slopes["radial_mm_per_n"]) - sensitivity["series_compliance_mm_per_n"])
            else "the correction of a plan error than the grasp's give: they teach the correction."
        ),
    ]
    return "\n".join(lines)

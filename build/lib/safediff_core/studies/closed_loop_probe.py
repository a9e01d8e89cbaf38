"""Closed-loop probes of a trained planner: the same scenarios run with one part of the policy changed.

Behaviour cloning can fit the demonstrations and still fail in closed loop. Which part of the policy
carries the failure shows when one part at a time is replaced and the same scenarios are re-run:

* ``as is``: the policy that is evaluated (one starting noise per episode, first state executed);
* ``force zeroed``: the force history replaced by zeros: what the force input contributes;
* ``zero start noise``: DDIM started from the noise's mean instead of one random draw per episode
  (a fixed draw freezes its sampling error into an offset that lasts the whole episode);
* ``oracle orientation``: the model's positions with the oracle's orientations: how much of the
  harmful force comes from a heading that lags the door;
* ``execute N``: N planned states executed per plan instead of one (Diffusion Policy executes
  several), i.e. fewer replans.

:func:`closed_loop_probe` runs every variant on the same scenarios (lockstep, batched plans) and
returns one metrics row per variant, with the first planned state's error against the oracle's plan
at the same observation (the on-policy label), in the arc's frame: its mean (a bias that persists
becomes force) and its spread, in mm, and the orientation error in degrees.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from safediff_core.paths import relative_to_root
from safediff_core.policies import OraclePlanner
from safediff_core.policies.learned import LearnedPlanner, plan_batch
from safediff_core.policies.planners import ArcFollowerConfig, PlannerContext
from safediff_core.sim.transforms import quat_conjugate, quat_multiply
from safediff_core.utils.atomic import write_json_atomic, write_text_atomic
from safediff_core.utils.provenance import git_commit, machine_description
from safediff_core.utils.threads import torch_threads


@dataclass(frozen=True)
class Variant:
    """One change to the evaluated policy."""

    name: str
    zero_force: bool = False
    zero_noise: bool = False
    oracle_orientation: bool = False
    execute: int = 1


VARIANTS = (
    Variant("as is"),
    Variant("force zeroed", zero_force=True),
    Variant("zero start noise", zero_noise=True),
    Variant("oracle orientation", oracle_orientation=True),
    Variant("execute 2", execute=2),
    Variant("execute 4", execute=4),
)


class ProbePlanner(LearnedPlanner):
    """A :class:`LearnedPlanner` with one :class:`Variant`'s change (batched with :func:`plan_batch`) that
    records, at every plan, its first state's error against the oracle's plan (``errors``: rows of
    tangential, radial, vertical in m and the orientation error in rad)."""

    def __init__(self, base: LearnedPlanner, variant: Variant) -> None:
        super().__init__(base.model, base.normalizer, base.sample_steps, base.ensemble_decay)
        self.variant = variant
        self._oracle = OraclePlanner(ArcFollowerConfig(horizon=self.horizon))
        self.errors: list[np.ndarray] = []

    def replica(self) -> ProbePlanner:
        return ProbePlanner(self, self.variant)

    def reset(self, context: PlannerContext) -> None:
        super().reset(context)
        if self.variant.zero_noise and self._noise is not None:
            self._noise = torch.zeros_like(self._noise)
        self._oracle.reset(context)

    def model_inputs(self, obs):
        image, state, force = super().model_inputs(obs)
        return image, state, torch.zeros_like(force) if self.variant.zero_force else force

    def _finish(self, normalised: np.ndarray, obs) -> np.ndarray:
        from safediff_core.studies.diagnosis import in_arc_frame

        plan = super()._finish(normalised, obs)
        oracle = self._oracle.plan(obs)
        if self.variant.oracle_orientation:
            plan[:, 3:] = oracle[: len(plan), 3:]
        position = in_arc_frame((plan[0, :3] - oracle[0, :3])[None], oracle[None])[0]
        self.errors.append(np.append(position, turn_angle(plan[0, 3:], oracle[0, 3:])))
        return plan


def turn_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) of the turn between unit quaternions ``a`` and ``b`` (arrays (..., 4)); from the
    relative quaternion's vector part, exact near zero where ``arccos`` of the dot product is not."""
    relative = quat_multiply(np.asarray(a, dtype=np.float64), quat_conjugate(np.asarray(b, dtype=np.float64)))
    return 2.0 * np.arctan2(np.linalg.norm(relative[..., :3], axis=-1), np.abs(relative[..., 3]))


def error_summary(errors: np.ndarray) -> dict[str, float]:
    """Mean and spread (mm) of the first state's error per arc axis, and the mean orientation error (deg)."""
    out = {}
    for i, axis in enumerate(("tangential", "radial", "vertical")):
        out[f"{axis}_bias_mm"] = float(1e3 * errors[:, i].mean())
        out[f"{axis}_sd_mm"] = float(1e3 * errors[:, i].std())
    out["orientation_err_deg"] = float(np.degrees(errors[:, 3].mean()))
    return out


def closed_loop_probe(
    checkpoint: Path,
    split: str = "test_unseen",
    episodes: int = 20,
    seed: int = 0,
    variants: tuple[Variant, ...] = VARIANTS,
) -> pd.DataFrame:
    """Every variant on the same ``episodes`` scenarios of ``split``; one metrics row per variant,
    planned on two torch threads."""
    base = LearnedPlanner.from_checkpoint(Path(checkpoint))
    with torch_threads(2):
        return _probe_variants(base, split, episodes, seed, variants)


def write_closed_loop_probe(
    checkpoint: Path, out_stem: Path, split: str = "test_unseen", episodes: int = 20, seed: int = 0
) -> dict:
    """Run :func:`closed_loop_probe` and write ``out_stem.json`` (rows, checkpoint relative to the project
    root, commit, machine, wall time) and ``out_stem.md``; returns the record."""
    start = time.perf_counter()
    table = closed_loop_probe(checkpoint, split, episodes, seed)
    record = {
        "checkpoint": relative_to_root(checkpoint),
        "split": split,
        "episodes": episodes,
        "seed": seed,
        "commit": git_commit(),
        "machine": machine_description(),
        "wall_time_s": round(time.perf_counter() - start, 1),
        "rows": table.to_dict(orient="records"),
    }
    out_stem = Path(out_stem)
    write_json_atomic(out_stem.with_suffix(".json"), record)
    header = (
        f"Closed-loop probe of `{out_stem.name.removeprefix('closed_loop_probe-')}` on {episodes} {split} "
        f"scenarios (base seed {seed}), commit `{record['commit'][:12]}`.\n\n"
    )
    write_text_atomic(out_stem.with_suffix(".md"), header + table.to_markdown(index=False, floatfmt=".2f") + "\n")
    return record


def _probe_variants(
    base: LearnedPlanner, split: str, episodes: int, seed: int, variants: tuple[Variant, ...]
) -> pd.DataFrame:
    from safediff_core.policies.rollout import run_episodes_lockstep
    from safediff_core.sim.env import DoorOpeningEnv
    from safediff_core.task.metrics import compute_metrics
    from safediff_core.task.scenarios import scenario_set
    from safediff_core.task.splits import get_split

    scenarios = scenario_set(split, episodes, seed)
    envs = [DoorOpeningEnv(get_split(split).env_config()) for _ in range(min(episodes, 20))]
    rows = []
    try:
        for variant in variants:
            planners = [ProbePlanner(base, variant) for _ in envs]
            results = run_episodes_lockstep(envs, planners, scenarios, plan_many=plan_batch, execute=variant.execute)
            metrics = compute_metrics(pd.concat([r.trace for r in results], ignore_index=True))
            errors = np.concatenate([np.asarray(p.errors) for p in planners if p.errors])
            rows.append(
                {
                    "variant": variant.name,
                    **{k: metrics[k] for k in ("SuR", "AHF", "MHF", "SaR95@5")},
                    **error_summary(errors),
                }
            )
    finally:
        for env in envs:
            env.close()
    return pd.DataFrame(rows)


@torch.no_grad()
def open_loop_errors(
    checkpoint: Path, dataset_dir: Path, split: str = "train", episodes: list[int] | None = None, seed: int = 0
) -> dict[str, float]:
    """The first planned state's error against the demonstration's label on recorded windows (one random
    start noise per window, ``seed``), in the same terms as the closed-loop rows: what the fit looks
    like where the validation loss measures it."""
    from safediff_core.data.windows import WindowDataset
    from safediff_core.models.checkpoint import load_checkpoint
    from safediff_core.studies.diagnosis import in_arc_frame
    from safediff_core.training.loop import assemble_batch

    model, normalizer, _ = load_checkpoint(Path(checkpoint))
    windows = WindowDataset(dataset_dir, split, episodes, normalizer=normalizer)
    tensors = windows.tensors()
    generator = torch.Generator().manual_seed(seed)
    plans = []
    for start in range(0, len(windows), 256):
        index = torch.arange(start, min(start + 256, len(windows)))
        batch = assemble_batch(tensors, index, torch.device("cpu"))
        normalised = model.sample(batch["image"], batch["state"], batch["force_history"], generator=generator)
        plans.append(normalizer.unnormalize_label(normalised.numpy(), windows.states[index.numpy()]))
    plan = np.concatenate(plans)[:, 0].astype(np.float64)
    label = windows.labels.astype(np.float64)
    position = in_arc_frame(plan[:, :3] - label[:, 0, :3], label)
    quat = plan[:, 3:] / np.linalg.norm(plan[:, 3:], axis=1, keepdims=True)
    angle = turn_angle(quat, label[:, 0, 3:])
    return {"windows": len(windows), **error_summary(np.column_stack([position, angle]))}

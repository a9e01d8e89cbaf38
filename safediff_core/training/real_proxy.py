"""The real-proxy trainings of Table 2: which method trains on what share of the real-proxy
demonstrations, from scratch or from its main-simulator model.

The paper (Sec. 5) trains See-Hear-Feel and SafeDiff V+T on its real demonstrations alone, and V+T
pre-trained in simulation then fine-tuned on 20% of them; our rows add the zero-shot simulation models
(no real-proxy data) and Haptic-ACT fine-tuned the same way. What a recipe trains on is decided here,
below the studies that evaluate it (``studies.table2``) and the shipping that exports its models.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from safediff_core.data.generate import default_dataset_dir
from safediff_core.training.loop import TrainingData
from safediff_core.training.runs import run_dir_for


@dataclass(frozen=True)
class Recipe:
    """One row family of Table 2: a method and its training set."""

    key: str
    method: str
    training: str
    """The training set as the paper names it (with "Real-proxy" for our domain)."""
    fraction: float
    """Share of the real-proxy demonstrations used (0: none, the zero-shot row)."""
    pretrained: bool
    """Starts from the main simulator's model of the same method."""
    in_paper: bool = True


RECIPES: tuple[Recipe, ...] = (
    Recipe("shf_real", "shf", "Real-proxy 100%", 1.0, False),
    Recipe("safediff_real", "safediff", "Real-proxy 100%", 1.0, False),
    Recipe("safediff_sim_real20", "safediff", "Sim 100% + Real-proxy 20%", 0.2, True),
    Recipe("safediff_sim", "safediff", "Sim 100% (zero-shot, ours)", 0.0, True, in_paper=False),
    Recipe("haptic_act_sim", "haptic_act", "Sim 100% (zero-shot, ours)", 0.0, True, in_paper=False),
    Recipe("haptic_act_sim_real20", "haptic_act", "Sim 100% + Real-proxy 20%", 0.2, True, in_paper=False),
)


def training_data(recipe: Recipe, proxy_dataset: Path, sim_run: Path) -> TrainingData | None:
    """What ``recipe`` trains on; ``None`` for the zero-shot row (it uses ``sim_run`` as it is)."""
    if recipe.fraction == 0.0:
        return None
    init = Path(sim_run) / "best" if recipe.pretrained else None
    return TrainingData(Path(proxy_dataset), "proxy_train", recipe.fraction, init)


def trained_recipe_runs(artifacts_dir: Path, profile: str, seed: int = 0) -> dict[str, Path]:
    """Where ``make reproduce`` keeps each trained recipe's run (the rows with real-proxy data),
    complete or not: the runs :func:`recipe_runs` trains from the notebooks' simulation runs."""
    sim_data = default_dataset_dir(artifacts_dir, profile, seed)
    proxy_data = default_dataset_dir(artifacts_dir, profile, seed, split="proxy_train")
    runs = {}
    for recipe in RECIPES:
        sim_run = run_dir_for(artifacts_dir, profile, recipe.method, sim_data, seed)
        data = training_data(recipe, proxy_data, sim_run)
        if data is not None:
            runs[recipe.key] = run_dir_for(artifacts_dir, profile, recipe.method, data, seed)
    return runs

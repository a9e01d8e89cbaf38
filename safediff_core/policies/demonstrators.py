"""Who makes a demonstration, by name: the planner whose plans label it, and the non-learned rule that may
execute it instead of the perturbed oracle (on-policy relabelling).

``generate --demonstrator NAME`` picks a labeller and ``generate --executor-rule NAME`` an executor;
both names enter the dataset's fingerprint. A trained model executes through its checkpoint instead
(``generate --executor RUN_DIR``), and the planners a table evaluates are the evaluation engine's
(``evaluation.planners``): this table holds only what makes demonstrations.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from safediff_core.errors import ConfigError
from safediff_core.policies.planners import ArcFollowerConfig, OraclePlanner, Planner
from safediff_core.policies.proprioceptive import ProprioceptivePlanner
from safediff_core.policies.reactive import ForceReactiveOracle, ReliefLaw

DEMONSTRATORS: dict[str, ReliefLaw | None] = {
    "oracle": None,
    "reactive": ReliefLaw(),
}
"""The labellers by name (``generate --demonstrator NAME``): ``oracle``, the privileged oracle, whose labels
under a push on the tool compensate the push it applies (``policies.privileged.push_compensated``); ``reactive``, the
oracle plus the relief :class:`~safediff_core.policies.reactive.ReliefLaw` reads off the observation."""


def labeller(
    name: str, expert: ArcFollowerConfig, arm_stiffness: float | None = None, law: ReliefLaw | None = None
) -> OraclePlanner:
    """The planner whose plans label a demonstration, for the arm of ``arm_stiffness`` (``None``: the
    paper's): the relief law's K is that arm's nominal stiffness. ``law``: another relief law than the
    demonstrator's own (a study comparing laws)."""
    if name not in DEMONSTRATORS:
        raise ConfigError(f"unknown --demonstrator {name!r}: choose one of {', '.join(DEMONSTRATORS)}")
    if law is not None and DEMONSTRATORS[name] is None:
        raise ConfigError(f"the {name!r} demonstrator has no relief law to replace")
    law = law or DEMONSTRATORS[name]
    if law is None:
        return OraclePlanner(expert)
    if arm_stiffness is not None:
        law = dataclasses.replace(law, stiffness_n_m=float(arm_stiffness))
    return ForceReactiveOracle(expert, law)


EXECUTOR_RULES: dict[str, Callable[[], Planner]] = {"proprio": ProprioceptivePlanner}
"""Non-learned executors of relabelled demonstrations, by name: ``proprio``, the proprioceptive rule
with the catalogue's one radius for every door, whose chunks miss the arc by what that radius gets
wrong, the error a vision estimate of the door's size leaves and the force then shows."""

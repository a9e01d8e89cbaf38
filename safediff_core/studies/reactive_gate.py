"""The force-reactive demonstrator's gate: is it a demonstrator worth imitating, before any model trains on it?

The demonstrator (``policies.demonstrators.DEMONSTRATORS["reactive"]``) labels with the oracle's plan plus
the relief of :class:`~safediff_core.policies.reactive.ReliefLaw`, a fixed law of the state and the
force window. Three checks, all on ``val`` scenarios (checkpoint-selection scenarios, never a test set):

(a) **Its own closed loop** as a planner (no demonstration perturbations), calm and under the default
    lean on the arm, beside the force-blind oracle and the admittance planner (the non-privileged
    ceiling). Bars: calm SuR >= 99 % with AHF within 0.5 N of the oracle's; under the lean SuR >= 90 %
    (reading b, each push's first tick exempt) and at least 15 points ahead of the force-blind oracle.
(b) **Identifiability**: a probe on its demonstrations under the lean, the 27-D state and the flattened
    8-tick force window of every tick to the cross-arc component of ``label[0] - tool``, fitted on three
    quarters of the episodes and scored on the held-out quarter, with and without the window: a small
    MLP (two hidden layers of 128) and a linear ridge probe. The compensating oracle's labels (which read
    the push) are the negative control. Bars: R^2 >= 0.9 with the window, <= 0.2 without it. (The exact
    recomputation of each label's relief from its stored observation is a test,
    ``tests/unit/test_reactive.py``.)
(c) **The label's slope** against the newest cross-arc force reading (mm/N): at least 0.1 against it.

**How the law's gains are chosen** (written before the fit; :func:`choose_law`): every law of the grid
runs (a) on the same ``val`` scenarios. Among the laws that meet both closed-loop bars, the one with the
lowest AHF under the lean is chosen; if none meets them, none is chosen and the gate fails there. The
probe and the slope are then measured on the chosen law's demonstrations only (their bars are checks,
not a selection).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from safediff_core.policies.reactive import ReliefLaw
from safediff_core.studies.table1 import interval_cell, interval_scores
from safediff_core.task.regime import CALM, LEAN, Regime

REPORTED = ("SuR", "AHF", "MHF")
ORACLE = "oracle (force-blind, privileged)"


@dataclass(frozen=True)
class GateBars:
    """The gate's targets (the module docstring)."""

    calm_sur: float = 99.0
    calm_ahf_margin_n: float = 0.5
    lean_sur: float = 90.0
    lean_lead_points: float = 15.0
    r2_with_force: float = 0.9
    r2_without_force: float = 0.2
    slope_mm_per_n: float = 0.1


LAW_GRID: dict[str, ReliefLaw] = {
    f"gain {gain:g}, leak {leak:g}": ReliefLaw(gain=gain, leak=leak) for gain in (0.5, 1.0) for leak in (0.3, 0.5)
}
"""The laws (a) compares. Gain 1 cancels a static error at the arm's stiffness with the newest reading
alone; 0.5 gives way by half of it. Leak 0.3 keeps 94 % of the weight on the window's 8 readings (the
issue's own positive control), 0.5 answers mostly the last three."""


def _planner(kind: str, law: ReliefLaw | None):
    from safediff_core.policies import AdmittancePlanner, OraclePlanner
    from safediff_core.policies.reactive import ForceReactiveOracle

    if kind == "oracle":
        return OraclePlanner()
    if kind == "admittance":
        return AdmittancePlanner()
    return ForceReactiveOracle(law=law)


def _closed_loop(_state: None, task: tuple) -> dict:
    """One variant on one regime's scenarios (a worker's task): its scores with 95 % intervals."""
    from safediff_core.policies import run_episode
    from safediff_core.sim.env import DoorOpeningEnv
    from safediff_core.task.scenarios import scenario_set

    name, kind, law, regime, split, episodes, seed = task
    env = DoorOpeningEnv(regime.env_config(split, render=False))
    planner = _planner(kind, law)
    try:
        traces = [
            run_episode(env, planner, seed=s.seed, door_id=s.door_id, episode=s.index).trace
            for s in scenario_set(split, episodes, seed)
        ]
    finally:
        env.close()
    scores = interval_scores(pd.concat(traces, ignore_index=True), REPORTED, strict_success=not regime.calm)
    condition = "calm" if regime.calm else "lean"
    return {"variant": name, "condition": condition, "split": split, "episodes": episodes, "seed": seed} | scores


def closed_loops(
    laws: Mapping[str, ReliefLaw], split: str = "val", episodes: int = 100, seed: int = 0, workers: int = 2
) -> list[dict]:
    """Check (a): every law of ``laws`` as a planner, beside the force-blind oracle and the admittance
    planner, calm and under the lean, on the same ``episodes`` scenarios of ``split`` (base ``seed``);
    one row per (variant, condition)."""
    from safediff_core.utils.executor import LocalExecutor

    variants = [
        ("oracle (force-blind, privileged)", "oracle", None),
        ("admittance (3 cm hinge error)", "admittance", None),
    ]
    variants += [(f"reactive oracle ({name}, privileged arc)", "reactive", law) for name, law in laws.items()]
    tasks = [(*v, regime, split, episodes, seed) for regime in (CALM, LEAN) for v in variants]
    outcomes = LocalExecutor(workers).map(_closed_loop, tasks)
    crashed = [tasks[o.index][0] for o in outcomes if o.crashed is not None]
    if crashed:
        raise RuntimeError(f"the workers running {', '.join(crashed)} died; run the gate again")
    return [o.result for o in outcomes]


def choose_law(rows: list[dict], laws: Mapping[str, ReliefLaw], bars: GateBars = GateBars()) -> str | None:
    """The law the module docstring's criterion picks from :func:`closed_loops`' rows, or ``None``."""
    by = {(r["variant"], r["condition"]): r for r in rows}
    oracle = ORACLE
    passing = []
    for name in laws:
        variant = f"reactive oracle ({name}, privileged arc)"
        calm, lean = by[variant, "calm"], by[variant, "lean"]
        calm_ok = calm["SuR"] >= bars.calm_sur and calm["AHF"] <= by[oracle, "calm"]["AHF"] + bars.calm_ahf_margin_n
        lean_ok = lean["SuR"] >= bars.lean_sur and lean["SuR"] >= by[oracle, "lean"]["SuR"] + bars.lean_lead_points
        if calm_ok and lean_ok:
            passing.append((lean["AHF"], name))
    return min(passing)[1] if passing else None


def mlp_r2(
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_test: np.ndarray,
    y_test: np.ndarray,
    seed: int = 0,
    hidden: int = 128,
    epochs: int = 300,
) -> float:
    """Held-out R^2 of a small MLP (two hidden layers of ``hidden``, ReLU) regressing ``y`` on standardised
    ``x``, trained with Adam on full batches, early-stopped on a fifth of the training rows."""
    import torch

    from safediff_core.utils.threads import torch_threads

    rng = np.random.default_rng(seed)
    mean, scale = x_train.mean(0), x_train.std(0)
    scale[scale < 1e-12] = 1.0
    y_mean, y_scale = float(y_train.mean()), float(y_train.std()) or 1.0

    def tensor(x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor((x - mean) / scale, dtype=torch.float32)

    order = rng.permutation(len(x_train))
    stop = order[: len(order) // 5]
    fit = order[len(order) // 5 :]
    xs, ys = tensor(x_train), torch.as_tensor((y_train - y_mean) / y_scale, dtype=torch.float32)
    with torch_threads(1):
        torch.manual_seed(seed)
        net = torch.nn.Sequential(
            torch.nn.Linear(x_train.shape[1], hidden),
            torch.nn.ReLU(),
            torch.nn.Linear(hidden, hidden),
            torch.nn.ReLU(),
            torch.nn.Linear(hidden, 1),
        )
        optimiser = torch.optim.Adam(net.parameters(), lr=3e-3, weight_decay=1e-5)
        best, best_state = float("inf"), None
        for _ in range(epochs):
            optimiser.zero_grad()
            loss = torch.nn.functional.mse_loss(net(xs[fit]).squeeze(1), ys[fit])
            loss.backward()
            optimiser.step()
            with torch.no_grad():
                held = float(torch.nn.functional.mse_loss(net(xs[stop]).squeeze(1), ys[stop]))
            if held < best:
                best, best_state = held, {k: v.clone() for k, v in net.state_dict().items()}
        net.load_state_dict(best_state)
        with torch.no_grad():
            predicted = net(tensor(x_test)).squeeze(1).numpy().astype(np.float64) * y_scale + y_mean
    residual = float(((y_test - predicted) ** 2).sum())
    return 1.0 - residual / max(float(((y_test - y_test.mean()) ** 2).sum()), 1e-300)


def identifiability(
    demonstrator: str, episodes: int = 96, seed: int = 0, regime: Regime = LEAN, law: ReliefLaw | None = None
) -> dict:
    """Checks (b) and (c) on ``episodes`` demonstrations of the ``train`` scenarios (base ``seed``) by
    ``demonstrator`` (with ``law`` for its relief, if given) in ``regime``: the held-out R^2 of the MLP and
    the linear probe with and without the force window, and the label's slope against the newest
    cross-arc force reading (mm/N)."""
    from safediff_core.studies.diagnosis import demonstration_offsets, label_force_slopes, ridge_r2

    env = regime.env_config("train")
    data = demonstration_offsets(env, episodes, seed, demonstrator=demonstrator, law=law)
    ids = np.unique(data.episodes)
    held_out = np.random.default_rng(seed).choice(ids, size=len(ids) // 4, replace=False)
    test = np.isin(data.episodes, held_out)
    y = 1e3 * data.label_offsets[:, 1]  # across the arc, mm
    window = data.force_histories.reshape(len(data.states), -1)
    features = {"state": data.states, "state + force window": np.hstack([data.states, window])}
    out: dict = {"demonstrator": demonstrator, "episodes": episodes, "seed": seed, "held_out_ticks": int(test.sum())}
    out["regime"] = regime.record()
    out["sd_cross_arc_mm"] = float(y.std())
    for name, x in features.items():
        out[f"mlp_r2 ({name})"] = mlp_r2(x[~test], y[~test], x[test], y[test], seed)
        out[f"linear_r2 ({name})"] = float(ridge_r2(x[~test], y[~test, None], x[test], y[test, None])[0])
    out["slope_mm_per_n"] = label_force_slopes(data)["radial_mm_per_n"]
    return out


def run_gate(episodes: int = 100, probe_episodes: int = 96, seed: int = 0, workers: int = 2) -> dict:
    """The whole gate: (a) for every law of :data:`LAW_GRID`, the choice, then (b) and (c) on the chosen
    law's demonstrations and on the compensating oracle's, the negative control. ``shipped_is_chosen``
    says whether ``DEMONSTRATORS["reactive"]`` (what ``generate --demonstrator reactive`` labels with) is
    the chosen law."""
    from safediff_core.policies.demonstrators import DEMONSTRATORS

    closed = closed_loops(LAW_GRID, "val", episodes, seed, workers)
    chosen = choose_law(closed, LAW_GRID)
    figures = {"episodes": episodes, "seed": seed, "bars": dataclasses.asdict(GateBars()), "chosen": chosen}
    figures |= {"laws": {name: dataclasses.asdict(law) for name, law in LAW_GRID.items()}, "closed_loops": closed}
    probes = []
    if chosen is not None:
        figures["shipped_is_chosen"] = DEMONSTRATORS["reactive"] == LAW_GRID[chosen]
        probes = [identifiability("reactive", probe_episodes, seed, law=LAW_GRID[chosen])]
        probes.append(identifiability("oracle", probe_episodes, seed))
    return figures | {"probes": probes, "verdicts": gate_verdicts(closed, probes, chosen)}


def gate_verdicts(closed: list[dict], probes: list[dict], chosen: str | None, bars: GateBars = GateBars()) -> dict:
    """Each bar of the gate, met or not, for the chosen law (``None``: (a) failed for every law)."""
    if chosen is None:
        return {"closed loop": False}
    reactive = next(p for p in probes if p["demonstrator"] == "reactive")
    return {
        "closed loop": True,
        "R2 with the window": reactive["mlp_r2 (state + force window)"] >= bars.r2_with_force,
        "R2 without it": reactive["mlp_r2 (state)"] <= bars.r2_without_force,
        "slope against the force": reactive["slope_mm_per_n"] <= -bars.slope_mm_per_n,
    }


def gate_markdown(record: dict) -> str:
    """The gate record as markdown: the closed loops, the chosen law, the probes and the verdicts."""
    figures = record["figures"]
    bars = GateBars(**figures["bars"])
    lines = [
        "# The force-reactive demonstrator's gate",
        "",
        f"Commit {record['git_commit'][:12]}, {record['machine'].get('cpu', record['machine']['processor'])}, "
        f"{record['wall_time_s'] / 60:.1f} min; `val` scenarios, base seed {figures['seed']}; every number below",
        "from `benchmarks/reactive_gate.py` (`studies.reactive_gate`).",
        "Privileged rows read the true arc (the oracle and the reactive oracle); the admittance planner reads",
        "only what a robot measures.",
        "",
        f"## (a) Closed loops ({figures['episodes']} scenarios each), SuR % [95 % CI] / AHF N [CI] / MHF N",
        "",
        "| variant | calm SuR | calm AHF | lean SuR (a) | lean SuR (b) | lean AHF | lean MHF |",
        "|---|---|---|---|---|---|---|",
    ]
    rows = {(r["variant"], r["condition"]): r for r in figures["closed_loops"]}
    for variant in dict.fromkeys(r["variant"] for r in figures["closed_loops"]):
        calm, lean = rows[variant, "calm"], rows[variant, "lean"]
        cells = [interval_cell(calm, "SuR", 0), interval_cell(calm, "AHF", 2)]
        cells += [interval_cell(lean, k, d) for k, d in (("SuR_a", 0), ("SuR", 0), ("AHF", 2))]
        lines.append(f"| {variant} | " + " | ".join(cells) + f" | {lean['MHF']:.1f} |")
    chosen = figures["chosen"]
    lines += [
        "",
        f"Bars: calm SuR >= {bars.calm_sur:g} % and AHF within {bars.calm_ahf_margin_n:g} N of the oracle's; "
        f"lean SuR (b) >= {bars.lean_sur:g} % and {bars.lean_lead_points:g} points ahead of the oracle. "
        f"Chosen (lowest lean AHF among those that meet them): **{chosen or 'none'}**"
        + (
            ""
            if chosen is None
            else f"; `generate --demonstrator reactive` labels with it: "
            f"{'yes' if figures['shipped_is_chosen'] else '**no**'}"
        )
        + ".",
        "",
        "## (b, c) Identifiability on the demonstrations under the lean",
        "",
        "Held-out R^2 (a quarter of the episodes) of the cross-arc component of `label[0] - tool`; slope of it",
        "against the newest cross-arc force reading.",
        "",
        "| labels | episodes | sd (mm) | MLP R^2 state | MLP R^2 state + window | linear R^2 state | "
        "linear R^2 state + window | slope mm/N |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in figures["probes"]:
        lines.append(
            f"| {p['demonstrator']} | {p['episodes']} | {p['sd_cross_arc_mm']:.2f} | {p['mlp_r2 (state)']:.3f} | "
            f"{p['mlp_r2 (state + force window)']:.3f} | {p['linear_r2 (state)']:.3f} | "
            f"{p['linear_r2 (state + force window)']:.3f} | {p['slope_mm_per_n']:+.3f} |"
        )
    lines += ["", "## Verdicts", ""]
    lines += [f"- {name}: {'met' if met else '**not met**'}" for name, met in figures["verdicts"].items()]
    return "\n".join(lines) + "\n"

"""The arc followers' lead schedule on stiffer arms, fitted on the oracle on ``val`` only.

    python benchmarks/arm_stiffness_schedule.py                     # ~6 min on 2 cores

Scores the oracle with the lead scaled by r**a and the speed regulator's gain by r**b (r the
series-stiffness ratio of the paper's arm to the stiffer one) for every (a, b) of the grid on 40
``val`` scenarios at 5 and 8 kN/m, picks the pair by the criterion of ``studies.arm_schedule`` (every
door open on every arm, then the paper's arm's pace), then scores the chosen pair and today's schedule
(a = b = 0) on 150 ``test_unseen`` scenarios on each arm. Writes
``benchmarks/results/arm_stiffness_schedule.{json,md}`` (resumable).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.policies.planners import GAIN_EXPONENT, LEAD_EXPONENT
from safediff_core.studies.arm_schedule import best_exponents, schedule_grid, schedule_markdown
from safediff_core.utils.atomic import write_text_atomic
from safediff_core.utils.provenance import machine_description

if __name__ == "__main__":
    paths = ProjectPaths.find()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arms", nargs="+", type=float, default=[3000.0, 5000.0, 8000.0])
    parser.add_argument("--lead-exponents", nargs="+", type=float, default=[0.4, 0.5, 0.6])
    parser.add_argument("--gain-exponents", nargs="+", type=float, default=[2.0, 3.0, 4.0])
    parser.add_argument("--episodes", type=int, default=40, help="val scenarios per fit cell")
    parser.add_argument("--test-episodes", type=int, default=150)
    parser.add_argument("--results", type=Path, default=paths.benchmark_results / "arm_stiffness_schedule.json")
    args = parser.parse_args()
    pairs = tuple((a, b) for a in args.lead_exponents for b in args.gain_exponents)
    rows = schedule_grid(tuple(args.arms), pairs, args.results, "val", args.episodes)
    chosen = best_exponents(rows)
    for pair in (chosen, (0.0, 0.0)):
        rows = schedule_grid(tuple(args.arms), (pair,), args.results, "test_unseen", args.test_episodes)
    in_code = (LEAD_EXPONENT, GAIN_EXPONENT)
    head = (
        f"The oracle on arms of mean stiffness {', '.join(f'{a:g}' for a in args.arms)} N/m (the paper's spread, "
        f"100 N/m), its lead scaled by r**a and its speed regulator's gain by r**b, r = K_s(3000)/K_s(arm); "
        f"95% scenario-bootstrap intervals, base seed 0; ticks: mean episode length (0.1 s each). The grid on "
        f"{args.episodes} `val` scenarios; chosen there (every door open on every arm, then the pace of the "
        f"paper's arm): a = {chosen[0]:g}, b = {chosen[1]:g}"
        + ("" if chosen == in_code else f" (the code's defaults: a = {in_code[0]:g}, b = {in_code[1]:g}; update them)")
        + f". On {args.test_episodes} `test_unseen` scenarios only the chosen pair and today's schedule (a = b = 0). "
        f"Machine: {machine_description()['processor']}; s: each row's seconds, "
        f"{sum(r['seconds'] for r in rows) / 60:.1f} min in all.\n\n"
    )
    write_text_atomic(args.results.with_suffix(".md"), head + schedule_markdown(rows))
    print(args.results.with_suffix(".md").read_text())

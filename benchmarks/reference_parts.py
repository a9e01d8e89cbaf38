"""Which part of the force-aware reference answers a regime: the arc fit or the force relief?

    python benchmarks/reference_parts.py --values 1 8
    python benchmarks/reference_parts.py --values 1 --lean 25

The admittance planner with its force relief off (gain 0) and with its arc fit held at the prior,
beside the whole planner, and under a lean the oracle that compensates each push once it has begun
(privileged), on the calibration study's 40 ``test_unseen`` scenarios; writes
``benchmarks/results/reference_parts.{json,md}`` (``safediff_core.studies.calibration.reference_parts``).
"""

from __future__ import annotations

import argparse
import json
import time

from safediff_core.paths import ProjectPaths
from safediff_core.studies.calibration import reference_parts
from safediff_core.utils.atomic import write_json_atomic, write_text_atomic
from safediff_core.utils.provenance import git_commit, machine_description

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--values", nargs="+", type=int, default=[1, 8], help="planned states executed per plan")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--lean", type=float, default=None, help="a lean on the tool of this force (N)")
    args = parser.parse_args()
    out = ProjectPaths.find().benchmark_results / "reference_parts"
    previous = json.loads(out.with_suffix(".json").read_text())["rows"] if out.with_suffix(".json").exists() else []
    start = time.perf_counter()
    rows = [{**r, "commit": git_commit()} for r in reference_parts(tuple(args.values), args.episodes, lean_n=args.lean)]
    key = lambda r: (r["execute"], r.get("lean_n"), r["variant"])  # noqa: E731
    rows = [r for r in previous if key(r) not in {key(n) for n in rows}] + rows
    wall = time.perf_counter() - start
    record = {"machine": machine_description(), "wall_time_s_last_call": round(wall, 1), "rows": rows}
    write_json_atomic(out.with_suffix(".json"), record)
    lines = [
        f"# The force-aware reference's parts ({args.episodes} `test_unseen` scenarios, base seed 0; commits "
        f"{', '.join(sorted({r['commit'][:12] for r in rows}))})",
        "",
        "SuR % [95% CI] (under the lean, reading (b): each push's first tick exempt; SuR (a): every state) / AHF N",
        "[95% CI] / MHF N. The lean: `tool_lean` of `sim.disturbance` at that force, 0.3 s of every 0.67 s.",
        "",
        "| planned states per plan | lean (N) | variant | SuR | SuR (a) | AHF | MHF |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lean = "calm" if r.get("lean_n") is None else f"{r['lean_n']:g}"
        sur_a = f"{r['SuR_a']:.0f}" if "SuR_a" in r else "-"
        lines.append(
            f"| {r['execute']} | {lean} | {r['variant']} | {r['SuR']:.0f} [{r['SuR_ci'][0]:.0f}, {r['SuR_ci'][1]:.0f}] "
            f"| {sur_a} | {r['AHF']:.2f} [{r['AHF_ci'][0]:.2f}, {r['AHF_ci'][1]:.2f}] | {r['MHF']:.1f} |"
        )
    write_text_atomic(out.with_suffix(".md"), "\n".join(lines) + "\n")
    print(out.with_suffix(".md").read_text())

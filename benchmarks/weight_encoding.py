"""int8 against float32 weights in closed loop, for every model ``make reproduce`` ships (the runs it
trained at ``quick``, seed 0, found under ``--artifacts``).

    python benchmarks/weight_encoding.py --episodes 20

Writes ``benchmarks/results/weight_encoding.json`` and ``.md`` (see ``safediff_core.studies.weight_encoding``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.shipping import shipped_sources
from safediff_core.studies.weight_encoding import encoding_comparison, encoding_record_markdown
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--artifacts", type=Path, default=ProjectPaths.find().artifacts)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "weight_encoding.json")
    args = parser.parse_args()
    main_runs, proxy_runs = shipped_sources(args.artifacts, "quick")
    runs = {**main_runs, **proxy_runs}
    missing = [name for name, run in runs.items() if not (run / "best" / "config.json").exists()]
    if missing:
        raise SystemExit(f"no trained run for {', '.join(missing)} under {args.artifacts}: run make reproduce first")

    def measure() -> dict:
        table = encoding_comparison(runs, episodes=args.episodes)
        rows = json.loads(table.to_json(orient="records"))
        return {"episodes": args.episodes, "seed": 0, "runs": {k: v.name for k, v in runs.items()}, "rows": rows}

    write_measurement(args.out, measure, encoding_record_markdown)
    print(Path(args.out).with_suffix(".md").read_text())

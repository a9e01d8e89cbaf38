"""int8 against float32 weights in closed loop, for every model ``make reproduce`` ships (the runs it
trained at ``quick``, seed 0, found under ``--artifacts``).

    python benchmarks/weight_encoding.py --episodes 20

Writes ``benchmarks/results/weight_encoding.json`` and ``.md`` (see ``safediff_core.studies.weight_encoding``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths
from safediff_core.studies.weight_encoding import main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--artifacts", type=Path, default=ProjectPaths.find().artifacts)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "weight_encoding.json")
    try:
        print(main(**vars(parser.parse_args())))
    except ConfigError as err:
        sys.exit(f"weight_encoding: {err}")

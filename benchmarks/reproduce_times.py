"""Where ``make reproduce`` spent its time in each of several checkouts, side by side.

    python benchmarks/reproduce_times.py /tmp/before /tmp/after --walls 2049 2189

Each ROOT is a clean clone that ran ``make reproduce``; reads its executed notebooks and training logs
(``safediff_core.perf.reproduce_times``) and writes the JSON and a markdown table beside it.
``--walls``: each command's whole wall time in seconds as its caller timed it (bootstrap and kernel
start-ups included), which the checkout does not record.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths
from safediff_core.perf.reproduce_times import main

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("roots", type=Path, nargs="+")
    parser.add_argument("--walls", type=float, nargs="+", help="each make reproduce's wall time (s), in order")
    parser.add_argument("--out", type=Path, default=ProjectPaths.find().benchmark_results / "reproduce_times.json")
    try:
        print(main(**vars(parser.parse_args())))
    except ConfigError as err:
        sys.exit(f"reproduce_times: {err}")

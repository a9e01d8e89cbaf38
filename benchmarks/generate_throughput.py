"""Dataset generation throughput for 1 and 2 workers and the projected time of the paper profile."""

from __future__ import annotations

import argparse
import json

from safediff_core.perf.bench import measure_generation

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=32)
    args = parser.parse_args()
    print(json.dumps(measure_generation(workers=(1, 2), episodes=args.episodes), indent=2))

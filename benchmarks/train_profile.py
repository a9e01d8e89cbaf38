"""Where SafeDiff's training time goes: phases of one step, top operators, and the speed-ups that
would change the arithmetic (fused AdamW, one thread per process), each checked for bit identity.

Writes ``benchmarks/results/train_profile.json`` and ``.md`` (see ``safediff_core.perf.train_profile``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.perf.train_profile import write_train_profile

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "train_profile.json")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    write_train_profile(args.out, args.threads)
    print(Path(args.out).with_suffix(".md").read_text())

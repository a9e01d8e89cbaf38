"""The reference episodes behind ``tests/data/golden_traces.parquet``.

Performance work must not change results: ``test_golden.py`` replays these episodes and compares
with the stored traces. Regenerate the file (``python tests/golden.py``) only for a change that is
meant to alter the physics, and say so in the commit.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from safediff_core.policies import GeometricPlanner, OraclePlanner, run_episode
from safediff_core.sim.env import DisturbanceConfig, DoorOpeningEnv, EnvConfig

GOLDEN_PATH = Path(__file__).parent / "data" / "golden_traces.parquet"
CASES = (
    ("oracle", 11, 4, False),
    ("geometric", 3, 50, False),
    ("oracle", 5, 54, True),
)


def golden_traces() -> pd.DataFrame:
    traces = []
    for i, (method, seed, door, disturbed) in enumerate(CASES):
        config = EnvConfig(camera=None, disturbance=DisturbanceConfig() if disturbed else None)
        env = DoorOpeningEnv(config)
        planner = OraclePlanner() if method == "oracle" else GeometricPlanner(0.03)
        traces.append(run_episode(env, planner, seed=seed, door_id=door, episode=i).trace)
        env.close()
    return pd.concat(traces, ignore_index=True)


if __name__ == "__main__":
    golden_traces().to_parquet(GOLDEN_PATH, index=False)
    print(f"wrote {GOLDEN_PATH}")

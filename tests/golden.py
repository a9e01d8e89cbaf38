"""The reference episodes behind ``tests/data/golden_traces.parquet``.

Performance work must not change results: ``test_golden.py`` replays these episodes and compares
with the stored traces. Regenerate the file (``python tests/golden.py``) only for a change that is
meant to alter the physics, and say so in the commit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from safediff_core.policies import GeometricPlanner, OraclePlanner, run_episode
from safediff_core.sim.disturbance import disturbance_of_kind
from safediff_core.sim.env import DoorOpeningEnv, EnvConfig

GOLDEN_PATH = Path(__file__).parent / "data" / "golden_traces.parquet"
FORCE_TOLERANCE_N = EnvConfig().grasp_stiffness * 1e-6
"""What one micrometre of the compliant grasp's spring is worth (0.02 N at 20 kN/m). The same code gives
other last bits on another CPU (numpy's and OpenBLAS's kernels are chosen by the instruction set), and
PyBullet's iterative contact solver, which stops at a residual, turns those into ~1e-3 N within a
second: a CI machine differed from the reference by up to 1.2e-3 N, in 5% of the values. A change of
behaviour moves these forces by newtons."""
ANGLE_TOLERANCE_DEG = 1e-3
"""About 15 micrometres at the handle."""
CASES = (
    ("oracle", 11, 4, False),
    ("geometric", 3, 50, False),
    ("oracle", 5, 54, True),
)


def golden_traces() -> pd.DataFrame:
    traces = []
    for i, (method, seed, door, disturbed) in enumerate(CASES):
        config = EnvConfig(camera=None, disturbance=disturbance_of_kind("target") if disturbed else None)
        env = DoorOpeningEnv(config)
        planner = OraclePlanner() if method == "oracle" else GeometricPlanner(0.03)
        traces.append(run_episode(env, planner, seed=seed, door_id=door, episode=i).trace)
        env.close()
    return pd.concat(traces, ignore_index=True)


def deviations_beyond_tolerance(actual: pd.DataFrame, expected: pd.DataFrame) -> dict[str, float]:
    """The largest deviation of every float column of ``expected`` that ``actual`` misses by more than its
    tolerance (time exactly, the door angle by :data:`ANGLE_TOLERANCE_DEG`, forces by
    :data:`FORCE_TOLERANCE_N`); the other columns (episode, step, flags, door, failure) must be equal."""
    floats = [c for c in expected.columns if pd.api.types.is_float_dtype(expected[c])]
    others = [c for c in expected.columns if c not in floats]
    pd.testing.assert_frame_equal(actual[others], expected[others])
    off = {}
    for column in floats:
        tolerance = {"t": 0.0, "door_angle_deg": ANGLE_TOLERANCE_DEG}.get(column, FORCE_TOLERANCE_N)
        deviation = float(np.max(np.abs(actual[column].to_numpy() - expected[column].to_numpy())))
        if not deviation <= tolerance:
            off[column] = deviation
    return off


if __name__ == "__main__":
    golden_traces().to_parquet(GOLDEN_PATH, index=False)
    print(f"wrote {GOLDEN_PATH}")

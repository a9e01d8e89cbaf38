"""The force probe's arithmetic on hand-made data: it finds a signal only the force carries."""

from __future__ import annotations

import numpy as np
import pytest

from safediff_core.studies.diagnosis import Offsets, force_probe, in_arc_frame, ridge_r2


def test_ridge_r2_is_one_for_a_linear_target_and_zero_for_noise():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 3))
    y = np.stack([x @ [1.0, -2.0, 0.5], rng.normal(size=400)], axis=1)
    r2 = ridge_r2(x[:300], y[:300], x[300:], y[300:], ridge=1e-9)
    assert r2[0] == pytest.approx(1.0, abs=1e-6)
    assert abs(r2[1]) < 0.1


def test_the_probe_credits_the_force_with_what_only_the_force_says():
    rng = np.random.default_rng(1)
    n, episodes = 2000, np.repeat(np.arange(100), 20)
    states = rng.normal(size=(n, 27))
    forces = rng.normal(size=(n, 8, 3))
    offsets = np.stack([states[:, 0], -0.05 * forces[:, -1, 0], 0.02 * forces[:, -1, 2]], axis=1) * 1e-3
    data = Offsets(states, forces, offsets, np.zeros((n, 3)), episodes, np.tile([1.0, 0.0, 0.0], (n, 1)))
    table = force_probe(data).set_index("features")
    assert table.loc["state", "R2_tangential"] > 0.99
    assert table.loc["state", "R2_radial"] < 0.05 and table.loc["state + force history", "R2_radial"] > 0.99


def test_arc_frame_components():
    labels = np.zeros((1, 2, 7))
    labels[0, 1, :3] = [0.0, 0.01, 0.0]  # moving along +y: tangent y, radial = z x y = -x
    assert in_arc_frame(np.array([[1.0, 2.0, 3.0]]), labels) == pytest.approx(np.array([[2.0, -1.0, 3.0]]))

"""The saved meshcat scenes open in a real browser: headless Chromium loads an episode's HTML and
draws it, and the screenshot is not blank and shows the door's panel (its colour, lit).

Skipped, saying why, on a machine without Chromium (``.ci/run`` installs Debian's ``chromium``).
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def _screenshot(html, png) -> np.ndarray:
    import matplotlib.image as mpimg

    subprocess.run(
        [
            CHROMIUM,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=900,600",
            "--virtual-time-budget=3000",
            f"--screenshot={png}",
            html.as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=180,
    )
    return mpimg.imread(png)[..., :3].reshape(-1, 3)


def _share_of_colour(pixels: np.ndarray, rgb) -> float:
    """Share of pixels of ``rgb``'s hue (any lighting): unit colour vectors within a small angle."""
    unit = pixels / np.maximum(np.linalg.norm(pixels, axis=1, keepdims=True), 1e-6)
    target = np.asarray(rgb, dtype=float) / np.linalg.norm(rgb)
    return float(np.mean((unit @ target > 0.998) & (pixels.sum(axis=1) > 0.3)))


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (apt-get install chromium)")
def test_an_episode_scene_draws_the_door_in_headless_chromium(tmp_path):
    from safediff_core.policies import OraclePlanner, PlannerContext
    from safediff_core.sim.env import DoorOpeningEnv, EnvConfig
    from safediff_core.viz.meshcat_scene import SceneRecorder, save_episode_scene

    env = DoorOpeningEnv(EnvConfig(camera=None))
    obs, _ = env.reset(seed=0, options={"door_id": 4})
    planner = OraclePlanner()
    planner.reset(PlannerContext.of(env, np.random.default_rng(0)))
    recorder = SceneRecorder()
    recorder.capture(env)
    for _ in range(5):
        obs, *_ = env.step(planner.plan(obs)[0])
        recorder.capture(env)
    panel = env.door_spec.panel_rgb[:3]
    html = save_episode_scene(env, recorder, tmp_path / "scene.html")
    env.close()
    blank = tmp_path / "blank.html"
    blank.write_text("<html><body style='background:white'></body></html>")

    pixels = _screenshot(html, tmp_path / "scene.png")
    assert pixels.std() > 0.05, "the scene rendered blank"
    assert _share_of_colour(pixels, panel) > 0.005, "the door's panel is not in view"
    assert _share_of_colour(_screenshot(blank, tmp_path / "blank.png"), panel) == 0.0

"""What a camera frame costs with the robot's full and decimated meshes, and what the image loses.

Both robots run the same oracle episode (the bench's door and seed) with a frame at every tick; their
physics is one and the same (``sim.robot_model``: only the visual meshes differ), which is checked
here on the whole trace, so the frames of one tick show the same scene and their pixels compare
directly. The two are measured round by round, alternated, so a slower stretch of the machine falls
on both.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from safediff_core.perf.bench import BENCH_DOOR, BENCH_SEED
from safediff_core.policies import OraclePlanner, run_episode
from safediff_core.sim.env import CameraConfig, DoorOpeningEnv, EnvConfig
from safediff_core.sim.robot_model import ROBOT_MESHES


def _episode(meshes: str) -> tuple[float, float, np.ndarray, object]:
    """One oracle episode with a frame at every tick: its seconds, one frame's median milliseconds, the
    frames (T, H, W, 3) and the trace."""
    env = DoorOpeningEnv(EnvConfig(camera=CameraConfig(robot_meshes=meshes)))
    try:
        start = time.perf_counter()
        result = run_episode(env, OraclePlanner(), seed=BENCH_SEED, door_id=BENCH_DOOR, record_frames=True)
        episode_s = time.perf_counter() - start
        times = []
        for _ in range(50):
            tick = time.perf_counter()
            env.render()
            times.append(time.perf_counter() - tick)
    finally:
        env.close()
    return episode_s, 1e3 * statistics.median(times), np.asarray(result.frames), result.trace


def render_cost(rounds: int = 5) -> dict:
    """Per robot: the median frame milliseconds and episode seconds over ``rounds`` alternated rounds;
    the image difference of the decimated robot's frames from the full one's; whether the traces agree."""
    per: dict[str, dict[str, list[float]]] = {m: {"frame_ms": [], "episode_s": []} for m in ROBOT_MESHES}
    frames, traces = {}, {}
    for _ in range(rounds):
        for meshes in ROBOT_MESHES:
            episode_s, frame_ms, frames[meshes], traces[meshes] = _episode(meshes)
            per[meshes]["frame_ms"].append(frame_ms)
            per[meshes]["episode_s"].append(episode_s)
    full, decimated = (frames[m].astype(np.int16) for m in ("full", "decimated"))
    difference = np.abs(full - decimated)
    out = {
        "rounds": rounds,
        "door": BENCH_DOOR,
        "seed": BENCH_SEED,
        "frames": len(full),
        "image": f"{full.shape[2]}x{full.shape[1]}",
        "traces_identical": bool(traces["full"].equals(traces["decimated"])),
        "pixels_changed_share": float((difference.max(axis=3) > 0).mean()),
        "mean_abs_level": float(difference.mean()),
        "max_abs_level": int(difference.max()),
    }
    for meshes, measured in per.items():
        out[meshes] = {key: statistics.median(values) for key, values in measured.items()}
        out[meshes]["runs"] = measured
    out["frame_speedup"] = out["full"]["frame_ms"] / out["decimated"]["frame_ms"]
    out["episode_speedup"] = out["full"]["episode_s"] / out["decimated"]["episode_s"]
    out["example_frames"] = {m: frames[m][len(full) // 2] for m in ROBOT_MESHES}
    return out


def render_cost_markdown(record: dict) -> str:
    f = record["figures"]
    machine = record["machine"]
    lines = [
        "# A camera frame with the robot's full and decimated meshes",
        "",
        f"Commit {record['git_commit'][:12]}, {machine.get('cpu', machine['processor'])}, "
        f"{record['wall_time_s']:.0f} s; `benchmarks/render_cost.py` (`safediff_core.perf.render_cost`). One oracle",
        f"episode (door {f['door']}, seed {f['seed']}, {f['frames']} frames of {f['image']}) per robot and round, "
        f"{f['rounds']} rounds alternated; medians.",
        "",
        "| robot | frame (ms) | episode with a frame a tick (s) |",
        "|---|---|---|",
    ]
    for meshes in ("full", "decimated"):
        lines.append(f"| {meshes} | {f[meshes]['frame_ms']:.2f} | {f[meshes]['episode_s']:.3f} |")
    lines += [
        "",
        f"Frame {f['frame_speedup']:.2f}x, episode {f['episode_speedup']:.2f}x. Traces of the two episodes "
        f"identical: {'yes' if f['traces_identical'] else '**no**'}. The decimated robot's frames differ from the",
        f"full one's in {100 * f['pixels_changed_share']:.1f} % of their pixels, by {f['mean_abs_level']:.2f} levels "
        f"of 255 on average (at most {f['max_abs_level']}).",
    ]
    return "\n".join(lines) + "\n"


def example_figure(frames: dict[str, np.ndarray]):
    """The middle frame of the episode with each robot (``render_cost``'s ``example_frames``, taken out of
    the record before it is written), and their difference (x4), side by side."""
    import matplotlib.pyplot as plt

    difference = np.clip(4 * np.abs(frames["full"].astype(int) - frames["decimated"].astype(int)), 0, 255)
    fig, axes = plt.subplots(1, 3, figsize=(7.5, 2.8))
    panels = (("full meshes", frames["full"]), ("decimated", frames["decimated"]), ("|difference| x 4", difference))
    for ax, (title, image) in zip(axes, panels, strict=True):
        ax.imshow(image.astype(np.uint8), interpolation="nearest")
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    return fig

"""What a camera frame costs with the robot's full and decimated meshes, and what the image loses
(``safediff_core.perf.render_cost``).

    python benchmarks/render_cost.py --rounds 5

Writes ``benchmarks/results/render_cost.{json,md}`` (commit, machine, wall time) and ``render_cost.png``
(the same tick's frame with each robot and their difference).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from safediff_core.perf.render_cost import example_figure, render_cost, render_cost_markdown
from safediff_core.utils.atomic import atomic_path
from safediff_core.utils.measurement import write_measurement

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "render_cost.json")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    examples = {}

    def measure() -> dict:
        figures = render_cost(args.rounds)
        examples.update(figures.pop("example_frames"))
        return figures

    write_measurement(args.out, measure, render_cost_markdown)
    with atomic_path(args.out.with_suffix(".png")) as tmp:
        example_figure(examples).savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    print(args.out.with_suffix(".md").read_text())

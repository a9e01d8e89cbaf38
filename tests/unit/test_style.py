"""One look for every figure: each method's colour, the censored recovery curve, the trace grid."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import rgb_to_hsv, to_rgb

from safediff_core.task.methods import METHOD_LABELS, METHODS, SHORT_LABELS, base_method
from safediff_core.viz.benchmark_plots import plot_recovery
from safediff_core.viz.figures import plot_force_traces
from safediff_core.viz.style import FALLBACK_COLOUR, method_colours

METHOD_COLOURS = {name: record.colour for name, record in METHODS.items()}


def test_every_method_has_its_own_colour_whatever_else_is_plotted():
    assert set(METHOD_COLOURS) == set(METHODS)
    assert len(set(METHOD_COLOURS.values())) == len(METHOD_COLOURS)
    alone = method_colours(["safediff"])
    among = method_colours(["oracle", "shf", "safediff", "haptic_act"])
    assert alone["safediff"] == among["safediff"] == METHOD_COLOURS["safediff"]


def test_a_variant_takes_its_methods_hue_and_an_unknown_key_the_fallback():
    assert base_method("safediff_v+dagger") == "safediff_v"
    assert base_method("haptic_act_sim_real20") == "haptic_act"
    assert base_method("safediff_vanilla") is None, "a key is a method's by a known suffix, not a prefix"
    from safediff_core.training.real_proxy import RECIPES

    assert all(base_method(recipe.key) == recipe.method for recipe in RECIPES)
    colours = method_colours(["safediff", "safediff+dagger", "safediff_sim_real20", "mystery"])
    assert len({colours[k] for k in ("safediff", "safediff+dagger", "safediff_sim_real20")}) == 3
    hue = rgb_to_hsv(to_rgb(METHOD_COLOURS["safediff"]))[0]
    for key in ("safediff+dagger", "safediff_sim_real20"):
        assert abs(rgb_to_hsv(to_rgb(colours[key]))[0] - hue) < 0.02, key
    assert colours["mystery"] == FALLBACK_COLOUR


def test_the_recovery_curve_stops_short_by_the_share_never_recovered():
    recovery = {"oracle": pd.Series([0.1, 0.2, np.nan, np.nan]), "safediff": pd.Series([0.0, 0.3, 0.4, 0.5])}
    fig = plot_recovery(recovery)
    lines = {line.get_label().split(" (")[0]: line for line in fig.axes[0].get_lines()}
    assert lines["oracle"].get_ydata()[-1] == 50.0
    assert lines["SafeDiff V+T"].get_ydata()[-1] == 100.0
    assert "50% never" in lines["oracle"].get_label()
    plt.close(fig)


def test_many_traces_wrap_onto_rows_of_four():
    trace = pd.DataFrame({"t": [0.0, 0.1], "harmful_force": [1.0, 2.0], "effective_force": [3.0, 4.0]})
    trace["door_angle_deg"] = [0.0, 1.0]
    fig = plot_force_traces({f"method {i}": trace for i in range(7)})
    visible = [ax for ax in fig.axes if ax.get_visible() and ax.get_title()]
    assert len(visible) == 7
    assert fig.get_size_inches()[0] <= 4.2 * 4 + 1e-9
    hidden = [ax for ax in fig.axes if not ax.get_visible()]
    assert len(hidden) == 2  # the eighth slot's two panels
    plt.close(fig)


def test_every_bar_carries_its_value_and_an_undefined_one_says_so():
    from safediff_core.viz.benchmark_plots import plot_benchmark_bars

    long = pd.DataFrame(
        [
            {"method": m, "split": "test_unseen", "metric": "SaR95@10", "value": v, "low": v, "high": v}
            for m, v in (("oracle", 0.0), ("safediff", np.nan))
        ]
    )
    fig = plot_benchmark_bars(long, metrics=("SaR95@10",))
    assert [t.get_text() for t in fig.axes[0].texts] == ["0", "n/a"]
    assert fig.axes[0].get_ylim() == (0.0, 115.0)
    plt.close(fig)


def test_a_force_panel_is_cut_above_an_outlier_and_the_paper_mark_is_not_a_cap():
    from safediff_core.studies.paper_tables import paper_table1
    from safediff_core.viz.benchmark_plots import plot_benchmark_bars

    values = {"oracle": 1.0, "admittance": 2.0, "safediff": 90.0}
    long = pd.DataFrame(
        [
            {"method": m, "split": "test_unseen", "metric": "AHF", "value": v, "low": v - 0.5, "high": v + 0.5}
            for m, v in values.items()
        ]
    )
    fig = plot_benchmark_bars(long, metrics=("AHF",), paper=paper_table1())
    ax = fig.axes[0]
    assert ax.get_ylim()[1] == pytest.approx(1.6 * 2.5)  # the next tallest bar's top, not the outlier's
    assert "90.0 ↑" in [t.get_text() for t in ax.texts]  # the cut bar keeps its value
    marks = ax.collections[-1]
    assert marks.get_paths()[0].vertices.shape[0] > 2  # a diamond, not the one-segment "_" of a cap
    assert [t.get_text() for t in ax.get_xticklabels()] == [SHORT_LABELS[m] for m in values]
    plt.close(fig)


def test_a_paper_value_near_ours_covers_none_of_our_value_labels_and_no_label_leaves_the_canvas():
    """The rendered worst case: every paper value exactly where our bar's value label is printed."""
    from safediff_core.viz.benchmark_plots import plot_benchmark_bars

    methods = ("oracle", "geometric", "safediff", "safediff_v", "shf", "unidoormanip", "haptic_act")
    ours = {m: 3.0 + 0.4 * i for i, m in enumerate(methods)}
    long = pd.DataFrame(
        [
            {"method": m, "split": "test_unseen", "metric": "AHF", "value": v, "low": v - 0.2, "high": v + 0.2}
            for m, v in ours.items()
        ]
    )
    paper = pd.DataFrame([{"method": m, "split": "test_unseen", "AHF": v + 0.35} for m, v in ours.items()])
    fig = plot_benchmark_bars(long, metrics=("AHF",), paper=paper)
    fig.canvas.draw()
    renderer, ax = fig.canvas.get_renderer(), fig.axes[0]
    labels = [t.get_window_extent(renderer) for t in ax.texts]
    marks = ax.collections[-1]
    radius = np.sqrt(marks.get_sizes()[0]) / 2 * fig.dpi / 72  # points to pixels
    centres = ax.transData.transform(marks.get_offsets())
    assert len(labels) == len(centres) == len(methods)
    for box, (cx, cy) in zip(labels, centres, strict=True):
        dx = max(box.x0 - cx, 0, cx - box.x1)
        dy = max(box.y0 - cy, 0, cy - box.y1)
        assert np.hypot(dx, dy) > radius, f"a paper mark at ({cx:.0f}, {cy:.0f}) covers the label {box}"
    canvas = fig.bbox
    for text in [*ax.texts, *ax.get_xticklabels(), ax.title]:
        box = text.get_window_extent(renderer)
        assert box.x0 >= canvas.x0 and box.x1 <= canvas.x1 and box.y0 >= canvas.y0 and box.y1 <= canvas.y1, text
    plt.close(fig)


def test_force_traces_are_titled_by_method_name_and_the_door_angle_is_in_the_legend():
    t = np.arange(0.1, 1.0, 0.1)
    trace = pd.DataFrame({"t": t, "harmful_force": t, "effective_force": t, "door_angle_deg": 10 * t})
    fig = plot_force_traces({"safediff_v": trace, "a run of my own": trace})
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [METHOD_LABELS["safediff_v"], "a run of my own"]
    legend = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert "door angle (right axis)" in legend
    plt.close(fig)

"""One look for every figure: a colour per method, the same in every notebook.

A reader who learns in notebook 04 that SafeDiff V+T is blue should find it blue in 05, 07 and 08. The
references are greys and brown (they are not competitors), the learned methods saturated colours.
A derived result key (``safediff+dagger``) or a real-proxy recipe (``safediff_sim_real20``) takes its
method's hue, darker or lighter, so a bar chart groups a method's variants by colour.
"""

from __future__ import annotations

from collections.abc import Iterable

from matplotlib.colors import to_hex, to_rgb

from safediff_core.experiments.methods import METHODS

METHOD_COLOURS: dict[str, str] = {
    "oracle": "#333333",
    "geometric": "#9a9a9a",
    "admittance": "#8c564b",
    "safediff": "#1f77b4",
    "safediff_v": "#17becf",
    "shf": "#2ca02c",
    "unidoormanip": "#9467bd",
    "haptic_act": "#ff7f0e",
}
"""Every method of :data:`~safediff_core.experiments.methods.METHODS`."""

FALLBACK_COLOUR = "#bcbd22"
"""A key that names no method (never silently one of the methods' colours)."""


def base_method(key: str) -> str | None:
    """The method a result key belongs to: itself, or the longest method name it starts with
    (``safediff_v+dagger`` -> ``safediff_v``, ``haptic_act_sim_real20`` -> ``haptic_act``)."""
    matches = [m for m in METHODS if key == m or key.startswith(m)]
    return max(matches, key=len) if matches else None


def _shade(colour: str, amount: float) -> str:
    """``amount`` > 0 mixes towards white, < 0 towards black (both in [-1, 1])."""
    rgb = to_rgb(colour)
    target = 1.0 if amount > 0 else 0.0
    return to_hex(tuple(c + abs(amount) * (target - c) for c in rgb))


def method_colours(keys: Iterable[str]) -> dict[str, str]:
    """A colour for each key: the method's own for the method, and for the other keys of one method
    (in the order given) alternately darker and lighter shades of it."""
    colours: dict[str, str] = {}
    variants: dict[str, int] = {}
    for key in dict.fromkeys(keys):
        method = base_method(key)
        if method is None:
            colours[key] = FALLBACK_COLOUR
        elif key == method:
            colours[key] = METHOD_COLOURS[method]
        else:
            n = variants[method] = variants.get(method, 0) + 1
            step = 0.3 * ((n + 1) // 2)
            colours[key] = _shade(METHOD_COLOURS[method], -step if n % 2 else step)
    return colours

"""One look for every figure: a colour per method (its record's), the same in every notebook.

A reader who learns in notebook 04 that SafeDiff V+T is blue should find it blue in 05, 07 and 08. The
references are greys and brown (they are not competitors), the learned methods saturated colours.
A derived result key (``safediff+dagger``) or a real-proxy recipe (``safediff_sim_real20``) takes its
method's hue, darker or lighter, so a bar chart groups a method's variants by colour.
"""

from __future__ import annotations

from collections.abc import Iterable

from matplotlib.colors import to_hex, to_rgb

from safediff_core.task.methods import METHODS, base_method

FALLBACK_COLOUR = "#bcbd22"
"""A key that names no method (never silently one of the methods' colours)."""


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
            colours[key] = METHODS[method].colour
        else:
            n = variants[method] = variants.get(method, 0) + 1
            step = 0.3 * ((n + 1) // 2)
            colours[key] = _shade(METHODS[method].colour, -step if n % 2 else step)
    return colours

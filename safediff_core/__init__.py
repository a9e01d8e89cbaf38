"""safediff: an open, runnable reproduction of SafeDiff (CoRL 2025) on a simulated KUKA iiwa14.

The folders are the layers, bottom first: ``utils`` (plumbing) and ``errors``, ``sim`` (the simulator),
``task`` (profiles, splits, scenarios, metrics), ``models``, ``policies``, ``data``, ``training``,
``experiments`` (the paper's tables), ``perf`` and ``viz``, then ``cli``. A module imports only from its
own layer or below.
"""

__version__ = "0.1.0"

"""safediff: an open, runnable reproduction of SafeDiff (CoRL 2025) on a simulated KUKA iiwa14.

The folders are the layers, bottom first: ``utils`` (plumbing), ``errors`` and ``paths`` (the project's
folders), ``sim`` (the simulator), ``task`` (the method records, profiles, splits, scenarios, metrics),
``models``, ``policies``, ``data``, ``training``, ``evaluation`` (the engine), ``shipping`` (shipped
models), ``studies`` (the paper's tables and the probes), ``perf``, ``viz`` and ``exercises``, then
``cli``. A module imports only from its own layer or below.
"""

__version__ = "0.1.0"

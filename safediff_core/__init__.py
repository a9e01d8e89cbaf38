"""safediff: an open, runnable reproduction of SafeDiff (CoRL 2025) on a simulated KUKA iiwa14.

Modules, one job each: ``doors`` (catalogue, URDF), ``randomization`` (the paper's table), ``env``
(PyBullet environment), ``controller`` (Cartesian impedance), ``arc`` (the safe trajectory and the
force decomposition), ``policies`` (planners and the receding-horizon loop), ``scenarios`` and
``profiles`` (what to run at which scale), ``evaluate`` and ``metrics`` (the paper's numbers),
``viz`` (figures and meshcat scenes), ``provenance`` (where every figure came from).
"""

__version__ = "0.1.0"

"""The simulator: the door catalogue, the paper's randomisation, the handle arc and force split, the
impedance law, the force-sensor model, the domains and the PyBullet environment itself.

Importing this package registers the environment with Gymnasium as ``safediff/DoorOpening-v0``.
"""

from safediff_core.sim.registration import ENV_ID, register_env

register_env()

__all__ = ["ENV_ID", "register_env"]

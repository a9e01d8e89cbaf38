"""The learned baselines of Table 1, on SafeDiff's shared blocks: See-Hear-Feel (``shf``),
UniDoorManip-style diffusion (``unidoormanip``) and Haptic-ACT (``haptic_act``)."""

"""Neural networks: shared blocks, SafeDiff (VMM encoder, TCM decoder), the baselines (``baselines/``),
the normaliser, the method registry and safetensors checkpoints.

Shape letters used everywhere: B batch, L planning horizon, D state dim (7), C channels,
K force tokens, H W image size. The networks know nothing of the environment; the normaliser maps
between their units and the world's.
"""

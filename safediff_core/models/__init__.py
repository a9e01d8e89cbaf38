"""Neural networks: shared blocks, SafeDiff (VMM encoder, TCM decoder) and, later, the baselines.

Shape letters used everywhere: B batch, L planning horizon, D state dim (7), C channels,
K force tokens, H W image size. The networks know nothing of normalisation or the environment.
"""

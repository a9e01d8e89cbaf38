"""Our open SafeDoorManip-style dataset: generation, sharded storage, the episode index, and the
torch ``Dataset`` of training windows (loaded lazily: importing this package does not import torch)."""

"""Performance: the bench figures and the profiles of a plan and of a training step."""

"""MuJoCo tasks: robot models and legged_gym-style terrain (the batched env is in progress)."""

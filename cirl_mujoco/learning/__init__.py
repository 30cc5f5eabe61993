"""Learned robots: training on the benchmark's own environments (ppo.py: `cirl-mujoco train`)."""

"""Evaluation: protocols (which episode a seed selects, what success is), the results table, prediction quality.

The lerobot-eval env types that use these live in `lerobot_slotmpc.envs.lerobot_envs`.
"""

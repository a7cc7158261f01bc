"""Shared fixtures: a tiny synthetic LeRobotDataset and tiny model sizes for real lerobot-train runs."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

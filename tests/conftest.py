"""Test-wide settings: offline Hub, headless MuJoCo, one torch thread (tiny models run fastest on one)."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

torch.set_num_threads(1)

"""Test-wide settings: offline Hub, headless MuJoCo, one torch thread (tiny models run fastest on one)."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

torch.set_num_threads(1)


def pytest_collection_modifyitems(items):
    """Tests marked `longest` first: with files spread over parallel workers, the longest one then runs
    beside all the others instead of after them."""
    items.sort(key=lambda item: item.get_closest_marker("longest") is None)

"""A fresh install needs no FFmpeg: torchcodec is left out (without FFmpeg's shared libraries it cannot load, and
LeRobot printed its loading tracebacks for every dataset it opened), and PyAV still reads video datasets."""

import importlib.metadata
import re

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset


def test_the_dependencies_leave_torchcodec_out():
    requirements = importlib.metadata.requires("lerobot_policy_slotmpc")
    names = {re.match(r"[\w.-]+", requirement).group().lower() for requirement in requirements}
    assert "torchcodec" not in names
    # LeRobot's dataset extra, which its metaworld and training extras include, requires torchcodec.
    assert [r for r in requirements if r.startswith("lerobot")] == ["lerobot==0.6.1"]


def test_video_datasets_are_read_with_pyav(tmp_path):
    camera = "observation.images.cam"
    features = {
        camera: {"dtype": "video", "shape": (32, 32, 3), "names": ["height", "width", "channels"]},
        "action": {"dtype": "float32", "shape": (2,), "names": None},
    }
    dataset = LeRobotDataset.create(
        "local/video", fps=10, features=features, root=tmp_path / "video", use_videos=True
    )
    for level in range(5):
        frame = {camera: np.full((32, 32, 3), 50 * level, np.uint8), "action": np.zeros(2, np.float32)}
        dataset.add_frame({**frame, "task": "grey levels"})
    dataset.save_episode()
    dataset.finalize()
    reread = LeRobotDataset("local/video", root=tmp_path / "video")
    assert reread._video_backend == "pyav"
    assert abs(reread[3][camera].mean().item() * 255 - 150) < 3

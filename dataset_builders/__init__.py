"""Simulator rollouts -> LeRobotDataset v3: random-exploration and expert datasets for the Slot-MPC tasks.

Run ``python -m dataset_builders --help``; README.md in this directory describes the dataset contract. From
Python: ``dataset_builders.build.build(dataset_builders.config.BuildConfig(...))``. This package module imports
only the metadata reader, which evaluation code uses (and which must not import `lerobot_slotmpc`, whose own
import chain reads metadata through this package).
"""

from dataset_builders.metadata import load_episode_metadata

__all__ = ["load_episode_metadata"]

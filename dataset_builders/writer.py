"""Writing episodes, in order, into a LeRobotDataset v3 plus the side files described in `metadata`.

Features (S = image size, k = the simulator's system-state size, A = its action size):
``observation.image`` image (S, S, 3) uint8, ``observation.environment_state`` float32 (k,) named by the
simulator's `state_names`,
``action`` float32 (A,), ``next.reward`` float32 (1,), ``next.success`` bool (1,); with masks also
``observation.segmentation`` uint8 (S, S), each pixel's object id (stored as an array, so it reads back
exactly), the names of the ids in ``meta/slotmpc_masks.json``.
"""

import json
import shutil
from pathlib import Path

import datasets
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.config import BuildConfig
from dataset_builders.metadata import BUILD_FILE, MASKS_KEY, write_episode_metadata, write_mask_names
from dataset_builders.rollout import Episode

_ROBOTS = {"metaworld": "sawyer", "robosuite": "panda"}


def dataset_features(image_size: int, state_names: list[str], action_dim: int, masks: bool) -> dict:
    features = {
        "observation.image": {
            "dtype": "image",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        },
        "observation.environment_state": {
            "dtype": "float32",
            "shape": (len(state_names),),
            "names": list(state_names),
        },
        "action": {"dtype": "float32", "shape": (action_dim,), "names": None},
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.success": {"dtype": "bool", "shape": (1,), "names": None},
    }
    if masks:
        features[MASKS_KEY] = {
            "dtype": "uint8",
            "shape": (image_size, image_size),
            "names": ["height", "width"],
        }
    return features


class DatasetWriter:
    """Appends episodes, in order, to a new LeRobotDataset at `root` (created with the first episode)."""

    def __init__(self, config: BuildConfig, root: Path):
        self.config, self.root = config, Path(root)
        self.dataset: LeRobotDataset | None = None
        self.rows: list[dict] = []
        self.object_names: list[str] = []  # the mask ids' names, from the simulator of the episodes
        datasets.disable_progress_bars()  # one "Map" bar per saved episode would drown the build's own bar

    def add(self, episode: Episode) -> None:
        if self.dataset is None:
            self.dataset = LeRobotDataset.create(
                self.config.repo_id,
                fps=episode.info["fps"],
                features=dataset_features(
                    self.config.image_size,
                    episode.info["state_names"],
                    episode.actions.shape[1],
                    self.config.records_masks,
                ),
                root=self.root,
                robot_type=_ROBOTS[self.config.suite],
                use_videos=False,
                video_backend="pyav",  # no videos: skips LeRobot's probing of torchcodec
            )
        task = episode.info["description"]
        for t in range(len(episode)):
            frame = {
                "observation.image": episode.frames[t],
                "observation.environment_state": episode.states[t],
                "action": episode.actions[t],
                "next.reward": episode.rewards[t : t + 1],
                "next.success": episode.successes[t : t + 1],
                "task": task,
            }
            if self.config.records_masks:
                frame[MASKS_KEY] = episode.object_ids[t]
            self.dataset.add_frame(frame)
        self.dataset.save_episode()
        self.object_names = episode.info["object_names"]
        self.rows.append(
            {
                "episode_index": len(self.rows),
                "seed": episode.seed,
                "start_state": episode.start_state,
                "suite": self.config.suite,
                "task": self.config.task,
                "kind": self.config.kind,
                "split": self.config.split,
                "success": episode.success,
                "object_moved": episode.object_moved,
                "length": len(episode),
            }
        )

    def finalize(self, summary: dict) -> None:
        """Closes the dataset's files and writes the side files; the dataset is complete afterwards."""
        self.dataset.finalize()
        shutil.rmtree(self.root / "images", ignore_errors=True)  # LeRobot's emptied PNG staging area
        write_episode_metadata(self.root, self.rows)
        (self.root / BUILD_FILE).write_text(json.dumps(summary, indent=2) + "\n")
        if self.config.records_masks:
            write_mask_names(self.root, self.object_names)

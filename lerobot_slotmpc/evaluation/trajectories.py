"""Reading recorded trajectories back from local LeRobotDatasets (built by `python -m dataset_builders`)."""

from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_IMAGE
from torch import Tensor


class EpisodeReader:
    """Whole episodes of a local LeRobotDataset: frames as float (T, 3, H, W) in [0, 1], actions (T, A)."""

    def __init__(self, root: str | Path, image_key: str = OBS_IMAGE):
        self.root = Path(root)
        if not (self.root / "meta" / "info.json").is_file():
            raise FileNotFoundError(
                f"no LeRobotDataset at {self.root} (meta/info.json is missing); build one with "
                "`python -m dataset_builders <suite> --task <task> --kind expert --split eval --root DIR`"
            )
        self.dataset = LeRobotDataset(f"local/{self.root.name}", root=self.root)
        if image_key not in self.dataset.features:
            raise KeyError(
                f"{self.root} has no '{image_key}' feature; it has {sorted(self.dataset.features)}"
            )
        self.image_key = image_key

    @property
    def num_episodes(self) -> int:
        return self.dataset.meta.total_episodes

    def _column(self, episode: int, key: str) -> Tensor:
        bounds = self.dataset.meta.episodes[episode]
        rows = self.dataset.hf_dataset.select_columns(key)
        return torch.stack(rows[bounds["dataset_from_index"] : bounds["dataset_to_index"]][key])

    def frames(self, episode: int) -> Tensor:
        return self._column(episode, self.image_key)

    def actions(self, episode: int) -> Tensor:
        return self._column(episode, ACTION)


def to_uint8_image(frame: Tensor) -> np.ndarray:
    """A (3, H, W) frame in [0, 1] as the simulator's uint8 (H, W, 3) array (exact for stored PNG frames)."""
    return (frame.permute(1, 2, 0) * 255).round().to(torch.uint8).numpy()

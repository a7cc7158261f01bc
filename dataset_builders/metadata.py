"""The per-episode side file of a built dataset: where it lives, how it is written and read back.

``meta/slotmpc_episodes.parquet`` has one row per episode: episode_index, seed, start_state (the flattened
`Simulator.get_state()` right after ``reset(seed)``; `Simulator.restore(seed, start_state)` returns to it),
suite, task, kind, split, success, object_moved and length. ``meta/slotmpc_build.json`` records the build's
settings and summary (expert success rate, fraction of episodes that moved an object, camera, fps).
Datasets built with object masks (feature `MASKS_KEY`: per pixel, the id of the object it shows) name the
objects in ``meta/slotmpc_masks.json``: ``{"objects": [name of id 0, name of id 1, ...]}``.
This module imports neither LeRobot nor the simulators, so evaluation code can use it cheaply.
"""

import json
from pathlib import Path

import numpy as np
import pandas as pd

EPISODES_FILE = "meta/slotmpc_episodes.parquet"
BUILD_FILE = "meta/slotmpc_build.json"
MASKS_FILE = "meta/slotmpc_masks.json"
MASKS_KEY = "observation.segmentation"


def write_episode_metadata(root: str | Path, rows: list[dict]) -> None:
    pd.DataFrame(rows).to_parquet(Path(root) / EPISODES_FILE, index=False)


def load_episode_metadata(root: str | Path) -> list[dict]:
    """Per-episode metadata of a dataset built here, ordered by episode_index (start_state as float64 array)."""
    table = pd.read_parquet(Path(root) / EPISODES_FILE).sort_values("episode_index")
    rows = []
    for record in table.to_dict("records"):
        row = {key: value.item() if isinstance(value, np.generic) else value for key, value in record.items()}
        row["start_state"] = np.asarray(row["start_state"], dtype=np.float64)
        rows.append(row)
    return rows


def write_mask_names(root: str | Path, names: list[str]) -> None:
    (Path(root) / MASKS_FILE).write_text(json.dumps({"objects": names}, indent=2) + "\n")


def load_mask_names(root: str | Path) -> list[str]:
    """The object name of each mask id (list index = id) of a dataset built with masks."""
    return json.loads((Path(root) / MASKS_FILE).read_text())["objects"]

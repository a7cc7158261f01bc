"""The per-episode side file of a built dataset: where it lives, how it is written and read back.

``meta/slotmpc_episodes.parquet`` has one row per episode: episode_index, seed, start_state (the flattened
`Simulator.get_state()` right after ``reset(seed)``; `Simulator.restore(seed, start_state)` returns to it),
suite, task, kind, split, success, object_moved and length. ``meta/slotmpc_build.json`` records the build's
settings and summary (expert success rate, fraction of episodes that moved an object, camera, fps).
This module imports neither LeRobot nor the simulators, so evaluation code can use it cheaply.
"""

from pathlib import Path

import numpy as np
import pandas as pd

EPISODES_FILE = "meta/slotmpc_episodes.parquet"
BUILD_FILE = "meta/slotmpc_build.json"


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

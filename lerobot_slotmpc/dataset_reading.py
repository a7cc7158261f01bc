"""LeRobot's dataset reader, made to read the rows of a training window once instead of once per feature.

A training sample of several frames (`delta_timestamps`) makes LeRobot's `DatasetReader._query_hf_dataset`
ask the Hugging Face dataset for each feature's rows separately (`hf_dataset[key][rows]`). LeRobot sets a
custom format on that dataset (`set_transform`), and under a custom format `datasets` formats every column
of the requested rows to return one of them, so a sample costs one full read of its rows per
`observation.*` feature and `action`: object masks and environment states are decoded for every query
although they are read for one. `query_rows_once` reads the union of the rows of every feature once and
gathers each feature's frames from it: the same tensors, in the same order. Installed on import of
`lerobot_slotmpc`; `benchmarks/dataset_reading.py` measures both readers on a dataset.
"""

import torch
from lerobot.datasets.dataset_reader import DatasetReader

LEROBOT_QUERY = DatasetReader._query_hf_dataset


def query_rows_once(reader: DatasetReader, query_indices: dict[str, list[int]]) -> dict:
    """`DatasetReader._query_hf_dataset` with one read of the hf_dataset for all features (videos skipped,
    as LeRobot's): feature -> tensor of its frames stacked in the order of its query indices."""
    relative = reader._absolute_to_relative_idx
    frames = {
        key: indices if relative is None else [relative[i] for i in indices]
        for key, indices in query_indices.items()
        if key not in reader._meta.video_keys
    }
    if not frames:
        return {}
    rows = sorted({row for indices in frames.values() for row in indices})
    table, position = reader.hf_dataset[rows], {row: n for n, row in enumerate(rows)}
    return {key: torch.stack([table[key][position[i]] for i in indices]) for key, indices in frames.items()}


def install() -> None:
    """Make LeRobot's dataset reader read each sample's rows once (idempotent)."""
    DatasetReader._query_hf_dataset = query_rows_once

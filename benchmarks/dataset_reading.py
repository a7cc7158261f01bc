"""Milliseconds per training sample read from a LeRobotDataset: LeRobot's reader against `query_rows_once`.

For each training stage, the sample is the window lerobot-train asks for (`resolve_delta_timestamps` of the
profile's config for that stage). Reads alternate between the two readers sample by sample, so a slower
spell of a shared machine hits both alike; the first samples are checked to be identical. The last line is
one JSON object of median milliseconds per sample. Usage:

    python benchmarks/dataset_reading.py --dataset-root ROOT [--config configs/cpu/button-press-v3/savi.yaml]
        [--stages savi dynamics policy] [--samples 40]
"""

import argparse
import json
import random
import statistics
import time
from pathlib import Path

import torch
from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from savi_step import profile_fields  # this folder's sibling benchmark

from lerobot_slotmpc import SlotMPCConfig
from lerobot_slotmpc.dataset_reading import LEROBOT_QUERY, query_rows_once

READERS = {"lerobot": LEROBOT_QUERY, "rows once": query_rows_once}


def read(dataset: LeRobotDataset, index: int, reader: str) -> tuple[dict, float]:
    DatasetReader._query_hf_dataset = READERS[reader]
    start = time.perf_counter()
    item = dataset[index]
    return item, time.perf_counter() - start


def same_items(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        torch.equal(a[k], b[k]) if isinstance(a[k], torch.Tensor) else a[k] == b[k] for k in a
    )


def stage_timings(root: Path, fields: dict, stage: str, samples: int) -> dict[str, float]:
    probe = LeRobotDataset("local/benchmark", root=root)
    windows = resolve_delta_timestamps(SlotMPCConfig(stage=stage, **fields), probe.meta)
    dataset = LeRobotDataset("local/benchmark", root=root, delta_timestamps=windows)
    indices = random.Random(0).sample(range(len(dataset)), samples)
    seconds = {reader: [] for reader in READERS}
    for n, index in enumerate(indices):
        items = {}
        for reader in READERS:
            items[reader], spent = read(dataset, index, reader)
            seconds[reader].append(spent)
        if n < 3 and not same_items(*items.values()):
            raise AssertionError(f"the readers disagree on sample {index} of the {stage} window")
    return {reader: 1000 * statistics.median(spent) for reader, spent in seconds.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset-root", type=Path, required=True)
    parser.add_argument("--config", type=Path, default=Path("configs/cpu/button-press-v3/savi.yaml"))
    parser.add_argument("--stages", nargs="+", default=["savi", "dynamics", "policy"])
    parser.add_argument("--samples", type=int, default=40)
    args = parser.parse_args()
    fields = profile_fields(args.config)
    result = {}
    for stage in args.stages:
        timings = stage_timings(args.dataset_root, fields, stage, args.samples)
        result[stage] = {reader: round(ms, 1) for reader, ms in timings.items()}
        print(
            f"{stage}: "
            + ", ".join(f"{reader} {ms} ms" for reader, ms in result[stage].items())
            + " per sample"
        )
    print(json.dumps(result))


if __name__ == "__main__":
    main()

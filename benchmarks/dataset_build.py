"""Dataset-building throughput: frames per second of whole builds (rollout, rendering and writing) per suite,
with one worker and with all cores.

    python benchmarks/dataset_build.py [--episodes 16] [--kind random] [--suites metaworld robosuite] [--masks]

Timings cover the complete `build` call, so the all-core figure includes starting the worker processes.
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata  # noqa: E402

from dataset_builders.build import build  # noqa: E402
from dataset_builders.config import BuildConfig  # noqa: E402

TASK = {"metaworld": "button-press-v3", "robosuite": "stack"}


def frames_per_second(suite: str, kind: str, episodes: int, workers: int, masks: bool, root: Path) -> float:
    config = BuildConfig(
        suite=suite, task=TASK[suite], kind=kind, root=root, episodes=episodes, workers=workers, masks=masks
    )
    start = time.perf_counter()
    build(config)
    elapsed = time.perf_counter() - start
    return LeRobotDatasetMetadata(config.repo_id, root=root).total_frames / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--kind", default="random", choices=["random", "expert"])
    parser.add_argument("--suites", nargs="+", default=list(TASK), choices=list(TASK))
    parser.add_argument(
        "--masks", action="store_true", help="also record object masks (observation.segmentation)"
    )
    args = parser.parse_args()
    cores = os.cpu_count()
    print(f"{'suite':<10} {'task':<16} {'kind':<7} {'masks':<5} {'workers':>7} {'frames/s':>9}")
    with tempfile.TemporaryDirectory() as scratch:
        for suite in args.suites:
            for workers in sorted({1, cores}):
                root = Path(scratch) / f"{suite}_{workers}"
                fps = frames_per_second(suite, args.kind, args.episodes, workers, args.masks, root)
                row = (
                    f"{suite:<10} {TASK[suite]:<16} {args.kind:<7} {args.masks!s:<5} {workers:>7} {fps:>9.1f}"
                )
                print(row, flush=True)


if __name__ == "__main__":
    main()

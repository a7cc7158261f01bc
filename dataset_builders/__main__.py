"""Command line: ``python -m dataset_builders <suite> --task <task> --kind random|expert --root DIR [...]``."""

import argparse
import json
import os
import sys

from dataset_builders import rollout
from dataset_builders.build import build
from dataset_builders.config import (
    DEFAULT_EPISODES,
    KINDS,
    RANDOM_EPISODE_LENGTH,
    SPLIT_SIZE,
    SPLITS,
    BuildConfig,
)
from lerobot_slotmpc.envs.simulators import TASKS


def _parser() -> argparse.ArgumentParser:
    defaults = ", ".join(
        f"{suite} {kind} {split}: {n}" for (suite, kind, split), n in DEFAULT_EPISODES.items()
    )
    parser = argparse.ArgumentParser(
        prog="python -m dataset_builders",
        description="Roll out random-exploration or scripted-expert episodes and write a LeRobotDataset v3.",
    )
    parser.add_argument("suite", help=f"one of {sorted(TASKS)}")
    parser.add_argument("--task", required=True, help=f"tasks: {TASKS}")
    parser.add_argument("--kind", required=True, help=f"one of {list(KINDS)}")
    parser.add_argument("--root", required=True, help="output directory (must not exist unless --overwrite)")
    parser.add_argument(
        "--split",
        default="train",
        help=f"one of {list(SPLITS)}; each split draws seeds from its own disjoint range of {SPLIT_SIZE} seeds",
    )
    parser.add_argument(
        "--episodes", type=int, help=f"episodes to keep (default per suite, kind, split: {defaults})"
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="offset of the first seed within the split's range"
    )
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count(), help="rollout processes (default: all cores)"
    )
    parser.add_argument("--image-size", type=int, default=64, help="square frame size in pixels")
    parser.add_argument(
        "--episode-length", type=int, help=f"steps per random episode (default {RANDOM_EPISODE_LENGTH})"
    )
    parser.add_argument(
        "--push-to-hub", metavar="REPO_ID", help="upload the finished dataset to this Hub repo"
    )
    parser.add_argument(
        "--masks",
        action=argparse.BooleanOptionalAction,
        help="record per-pixel object-id masks (observation.segmentation) of every frame "
        "(default: on for --split eval, off otherwise)",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --root")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        summary = build(BuildConfig(**vars(args)))
    except (ValueError, FileExistsError) as error:
        parser.error(str(error))
    finally:
        rollout.close_simulators()  # in-process simulators (--workers 1): free their GL contexts before exit
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

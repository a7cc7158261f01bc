"""The reader installed on import reads the same training samples as LeRobot's, on a real built dataset."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders import rollout
from dataset_builders.build import build
from lerobot_slotmpc import SlotMPCConfig
from lerobot_slotmpc.dataset_reading import LEROBOT_QUERY, query_rows_once
from tests.dataset_builders.helpers import tiny_config

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def random_with_masks(tmp_path_factory):
    """Two random button-press episodes of 20 steps with object masks: every feature the world model reads."""
    root = tmp_path_factory.mktemp("reading") / "random"
    build(tiny_config(root, "metaworld_random", masks=True))
    yield root
    rollout.close_simulators()


def items_of(dataset: LeRobotDataset, query) -> list[dict]:
    DatasetReader._query_hf_dataset = query
    try:
        return [dataset[i] for i in range(len(dataset))]
    finally:
        DatasetReader._query_hf_dataset = query_rows_once


def test_importing_the_package_installs_the_reader():
    assert DatasetReader._query_hf_dataset is query_rows_once


@pytest.mark.parametrize("episodes", [None, [1]], ids=["all episodes", "second episode only"])
def test_every_stage_window_reads_as_lerobot_reads_it(random_with_masks, episodes):
    """Every sample of every stage's window (padding at both episode ends included; an episode subset maps
    absolute to relative rows) is the same with either reader."""
    probe = LeRobotDataset("local/reading", root=random_with_masks)
    config = {"slot_burn_in": 2, "dynamics_horizon": 3, "savi_frames": 3, "policy_frames": 2}
    for stage in ("savi", "dynamics", "policy"):
        windows = resolve_delta_timestamps(SlotMPCConfig(stage=stage, **config), probe.meta)
        assert "observation.segmentation" in windows and "observation.environment_state" in windows
        dataset = LeRobotDataset(
            "local/reading", root=random_with_masks, episodes=episodes, delta_timestamps=windows
        )
        ours, lerobots = items_of(dataset, query_rows_once), items_of(dataset, LEROBOT_QUERY)
        assert any(item["observation.image_is_pad"].any() for item in ours)
        for mine, theirs in zip(ours, lerobots, strict=True):
            assert mine.keys() == theirs.keys()
            for key, value in mine.items():
                same = (
                    torch.equal(value, theirs[key])
                    if isinstance(value, torch.Tensor)
                    else value == theirs[key]
                )
                assert same, f"{stage}: {key} differs"


def test_the_benchmark_times_both_readers_on_every_stage(random_with_masks):
    command = [sys.executable, "benchmarks/dataset_reading.py", "--dataset-root", str(random_with_masks)]
    result = subprocess.run(
        command + ["--samples", "3"], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]
    timings = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(timings) == {"savi", "dynamics", "policy"}
    assert all(
        set(stage) == {"lerobot", "rows once"} and min(stage.values()) > 0 for stage in timings.values()
    )

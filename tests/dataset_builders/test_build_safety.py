"""The builder deletes and takes over only what it wrote, and rolls out a damaged cached episode again."""

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

import dataset_builders.__main__ as cli
from dataset_builders import load_episode_metadata, rollout
from dataset_builders.build import build
from tests.dataset_builders.helpers import interrupted_build, tiny_config

TINY = ["metaworld", "--task", "button-press-v3", "--kind", "random", "--episodes", "1"]
TINY += ["--episode-length", "3", "--workers", "1"]


@pytest.fixture(autouse=True)
def closed_simulators():
    """Frees the in-process simulators (and their GL contexts) of `build` after each test."""
    yield
    rollout.close_simulators()


def run_cli(root, *extra):
    return cli.main([*TINY, "--root", str(root), *extra])


@pytest.mark.parametrize("suffix", ["partial", "old"])
def test_a_foreign_folder_next_to_root_is_refused_and_kept(tmp_path, capsys, suffix):
    foreign = tmp_path / f"out.{suffix}"
    foreign.mkdir()
    (foreign / "keep.txt").write_text("keep")
    with pytest.raises(SystemExit) as exit_info:
        run_cli(tmp_path / "out")
    assert exit_info.value.code == 2
    assert f"out.{suffix} was not made by this builder" in capsys.readouterr().err
    assert (foreign / "keep.txt").read_text() == "keep"
    assert not (tmp_path / "out").exists()


def test_overwrite_replaces_only_a_dataset_or_an_empty_folder(tmp_path, capsys):
    root = tmp_path / "out"
    root.mkdir()
    (root / "notes.txt").write_text("keep")
    with pytest.raises(SystemExit):
        run_cli(root, "--overwrite")
    assert "is neither a LeRobotDataset (no meta/info.json) nor an empty folder" in capsys.readouterr().err
    assert (root / "notes.txt").read_text() == "keep"

    (root / "notes.txt").unlink()
    assert run_cli(root, "--overwrite") == 0  # an empty folder
    assert run_cli(root, "--overwrite", "--seed", "4") == 0  # a dataset
    assert load_episode_metadata(root)[0]["seed"] == 4
    assert LeRobotDataset("local/out", root=root).num_episodes == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"], "nothing of the builder is left behind"


def test_a_damaged_cached_episode_is_rolled_out_again(tmp_path, monkeypatch, capsys):
    config = tiny_config(tmp_path / "out", "metaworld_random", episodes=2, episode_length=3)
    seeds = interrupted_build(config, monkeypatch)
    [cached] = (tmp_path / "out.partial" / "episodes").glob("seed_*.npz")
    intact = cached.read_bytes()
    cached.write_bytes(intact[: len(intact) // 2])  # truncated, as by a full disk or a killed copy

    build(config)
    assert f"cached episode {cached} is damaged" in capsys.readouterr().err
    assert seeds == [0, 1], "the damaged episode is rolled out again, then the missing one"
    (tmp_path / "intact.npz").write_bytes(intact)
    with np.load(tmp_path / "intact.npz") as episode:
        expected = episode["frames"][0]
    frame = LeRobotDataset("local/out", root=config.root)[0]["observation.image"]
    np.testing.assert_array_equal((frame.permute(1, 2, 0) * 255).round().to(torch.uint8).numpy(), expected)

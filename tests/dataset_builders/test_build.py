"""Tiny real builds: dataset contract, determinism, replay in the simulator, resume, errors, Hub push."""

import json

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

import dataset_builders.__main__ as cli
from dataset_builders import load_episode_metadata
from dataset_builders.build import build
from dataset_builders.config import SPLIT_OFFSETS
from dataset_builders.metadata import BUILD_FILE
from lerobot_slotmpc.envs import make_simulator
from tests.dataset_builders.helpers import TINY_BUILDS, interrupted_build, tiny_config

ACTION_DIMS = {"metaworld": 4, "robosuite": 7}
FPS = {"metaworld": 80, "robosuite": 20}


def episode_arrays(root, repo_id="local/test"):
    """(frames uint8 (N, H, W, 3), actions) of a whole dataset."""
    dataset = LeRobotDataset(repo_id, root=root)
    frames = torch.stack([dataset[i]["observation.image"] for i in range(len(dataset))])
    frames = (frames.permute(0, 2, 3, 1) * 255).round().to(torch.uint8).numpy()
    return frames, np.stack([dataset[i]["action"].numpy() for i in range(len(dataset))])


@pytest.mark.parametrize("name", list(TINY_BUILDS))
def test_tiny_build_reloads_with_the_contract(tiny_datasets, name):
    config, summary = tiny_datasets(name)
    suite, task, kind, episodes, length = TINY_BUILDS[name]
    dataset = LeRobotDataset(config.repo_id, root=config.root)
    assert dataset.num_episodes == episodes and dataset.fps == FPS[suite]
    features = dataset.features
    assert features["observation.image"]["dtype"] == "image"
    assert tuple(features["observation.image"]["shape"]) == (64, 64, 3)
    assert features["observation.image"]["names"] == ["height", "width", "channels"]
    assert tuple(features["action"]["shape"]) == (ACTION_DIMS[suite],)
    assert features["next.success"]["dtype"] == "bool" and features["next.reward"]["dtype"] == "float32"
    item = dataset[0]
    assert item["observation.image"].shape == (3, 64, 64)
    assert item["observation.environment_state"].dtype == torch.float32
    assert item["task"] == summary["task_description"]

    rows = load_episode_metadata(config.root)
    assert [row["episode_index"] for row in rows] == list(range(episodes))
    assert {(row["suite"], row["task"], row["kind"], row["split"]) for row in rows} == {
        (suite, task, kind, "train")
    }
    assert [row["seed"] for row in rows] == sorted(row["seed"] for row in rows)
    for row in rows:
        episode = dataset.meta.episodes[row["episode_index"]]
        assert row["length"] == episode["length"] == (length or row["length"])
        last = dataset[episode["dataset_to_index"] - 1]
        if kind == "expert":
            assert row["success"] and bool(last["next.success"])
    assert json.loads((config.root / BUILD_FILE).read_text())["episodes"] == episodes
    assert summary["camera"] == ("corner2" if suite == "metaworld" else "agentview")
    if kind == "expert":
        assert 0 < summary["expert_success_rate"] <= 1


def test_windows_load_with_delta_timestamps(tiny_datasets):
    config, _ = tiny_datasets("metaworld_random")
    window = [i / FPS["metaworld"] for i in range(8)]
    dataset = LeRobotDataset(
        config.repo_id, root=config.root, delta_timestamps={"observation.image": window, "action": window}
    )
    item = dataset[0]
    assert item["observation.image"].shape == (8, 3, 64, 64) and item["action"].shape == (8, 4)


@pytest.mark.parametrize("name", ["metaworld_expert", "stack_expert", "square_expert"])
def test_expert_episodes_replay_to_success_from_their_start_state(tiny_datasets, name):
    config, _ = tiny_datasets(name)
    frames, actions = episode_arrays(config.root)
    sim = make_simulator(config.suite, config.task)
    start = 0
    for row in load_episode_metadata(config.root):
        first = sim.restore(row["seed"], row["start_state"])
        np.testing.assert_array_equal(first, frames[start])
        successes = [sim.step(action)[2] for action in actions[start : start + row["length"]]]
        assert successes[-1], "replaying the recorded actions must solve the task again"
        start += row["length"]
    sim.close()


def test_output_does_not_depend_on_workers_and_follows_the_seed(tiny_datasets, tmp_path):
    config, _ = tiny_datasets("metaworld_random")
    frames, actions = episode_arrays(config.root)
    parallel = build(tiny_config(tmp_path / "parallel", "metaworld_random", workers=2))
    parallel_frames, parallel_actions = episode_arrays(tmp_path / "parallel")
    np.testing.assert_array_equal(parallel_frames, frames)
    np.testing.assert_array_equal(parallel_actions, actions)
    assert parallel["seeds"] == [0, 1]

    shifted = build(tiny_config(tmp_path / "shifted", "metaworld_random", seed=5))
    shifted_frames, shifted_actions = episode_arrays(tmp_path / "shifted")
    assert shifted["seeds"] == [5, 6]
    assert not np.array_equal(shifted_frames[0], frames[0]) and not np.array_equal(shifted_actions, actions)


def test_splits_use_disjoint_seed_ranges(tmp_path):
    summary = build(
        tiny_config(tmp_path / "val", "metaworld_random", split="val", episodes=1, episode_length=5)
    )
    assert summary["seeds"] == [SPLIT_OFFSETS["val"]] * 2
    assert load_episode_metadata(tmp_path / "val")[0]["split"] == "val"


def test_an_interrupted_build_resumes_into_a_valid_dataset(tiny_datasets, tmp_path, monkeypatch):
    reference, _ = tiny_datasets("metaworld_random")
    config = tiny_config(tmp_path / "resumed", "metaworld_random")
    seeds = interrupted_build(config, monkeypatch)
    assert not config.root.exists(), "an interrupted build must not leave anything at --root"
    assert len(list((tmp_path / "resumed.partial" / "episodes").glob("seed_*.npz"))) == 1

    build(config)
    assert seeds == [1], "the rerun must reuse the cached episode and roll out only the missing one"
    assert not (tmp_path / "resumed.partial").exists()
    for resumed, fresh in zip(episode_arrays(config.root), episode_arrays(reference.root), strict=True):
        np.testing.assert_array_equal(resumed, fresh)


def run_cli(*args):
    return cli.main(list(args))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["mujoco", "--task", "x", "--kind", "random"],
            "unknown suite 'mujoco'; choose one of ['metaworld', 'robosuite']",
        ),
        (
            ["metaworld", "--task", "push-v3", "--kind", "random"],
            "choose one of ['button-press-v3', 'lever-pull-v3']",
        ),
        (["robosuite", "--task", "stack", "--kind", "play"], "unknown kind 'play'"),
        (["robosuite", "--task", "stack", "--kind", "random", "--split", "test"], "unknown split 'test'"),
        (
            ["metaworld", "--task", "button-press-v3", "--kind", "random", "--episodes", "0"],
            "episodes must be a positive",
        ),
        (
            ["metaworld", "--task", "button-press-v3", "--kind", "random", "--episodes", "-3"],
            "episodes must be a positive",
        ),
        (
            ["metaworld", "--task", "button-press-v3", "--kind", "random", "--split", "eval"],
            "pass --episodes",
        ),
        (
            ["metaworld", "--task", "button-press-v3", "--kind", "random", "--workers", "0"],
            "workers must be a positive",
        ),
    ],
)
def test_bad_arguments_give_clear_errors(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exit_info:
        run_cli(*args, "--root", str(tmp_path / "out"))
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_an_existing_dataset_is_kept_unless_overwrite(tmp_path, capsys):
    args = ["metaworld", "--task", "button-press-v3", "--kind", "random", "--episodes", "1"]
    args += ["--episode-length", "3", "--workers", "1", "--root", str(tmp_path / "out")]
    assert run_cli(*args) == 0
    with pytest.raises(SystemExit):
        run_cli(*args)
    assert "already exists; pass --overwrite" in capsys.readouterr().err
    assert run_cli(*args, "--overwrite", "--seed", "4") == 0
    assert load_episode_metadata(tmp_path / "out")[0]["seed"] == 4
    assert LeRobotDataset("local/out", root=tmp_path / "out").num_episodes == 1


def test_push_to_hub_uploads_the_finished_dataset(tmp_path, monkeypatch):
    import huggingface_hub
    import lerobot.datasets.lerobot_dataset as lerobot_dataset

    calls = []

    class FakeHfApi:
        def __init__(self, *args, **kwargs):
            pass

        def create_repo(self, repo_id, repo_type=None, **kwargs):
            calls.append(("create_repo", repo_id, repo_type))

        def upload_folder(self, *, repo_id, folder_path, repo_type, ignore_patterns, **kwargs):
            files = sorted(str(p.relative_to(folder_path)) for p in folder_path.rglob("*") if p.is_file())
            calls.append(("upload_folder", repo_id, repo_type, ignore_patterns, files))

        def delete_tag(self, repo_id, tag, repo_type=None):
            calls.append(("delete_tag", repo_id, tag))

        def create_tag(self, repo_id, tag, revision=None, repo_type=None):
            calls.append(("create_tag", repo_id, tag))

    monkeypatch.setattr(lerobot_dataset, "HfApi", FakeHfApi)
    monkeypatch.setattr(
        huggingface_hub.DatasetCard,
        "push_to_hub",
        lambda self, repo_id, **kw: calls.append(("card", repo_id)),
    )
    root = tmp_path / "pushed"
    build(tiny_config(root, "metaworld_random", episodes=1, episode_length=3, push_to_hub="someone/tiny"))
    assert [call[0] for call in calls] == ["create_repo", "upload_folder", "card", "delete_tag", "create_tag"]
    _, repo_id, repo_type, ignored, files = calls[1]
    assert (repo_id, repo_type, ignored) == ("someone/tiny", "dataset", ["images/"])
    assert {
        "meta/info.json",
        "meta/stats.json",
        "meta/slotmpc_episodes.parquet",
        "meta/slotmpc_build.json",
    } <= set(files)
    assert any(name.startswith("data/") for name in files)
    assert calls[-1] == ("create_tag", "someone/tiny", "v3.0")
    assert LeRobotDataset("someone/tiny", root=root).repo_id == "someone/tiny"

"""Fixtures for the evaluation tests: tiny expert evaluation splits (built by the real dataset builder) and
tiny untrained-but-loadable slot_mpc checkpoints."""

import shutil

import pandas as pd
import pytest
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION

from dataset_builders.build import build
from dataset_builders.config import BuildConfig
from dataset_builders.metadata import EPISODES_FILE
from lerobot_slotmpc import SlotMPCPolicy, make_slot_mpc_pre_post_processors
from tests.policy.helpers import tiny_config


def build_eval_split(root, suite: str, task: str, episodes: int):
    build(
        BuildConfig(
            suite=suite, task=task, kind="expert", root=root, split="eval", episodes=episodes, workers=1
        )
    )
    return root


@pytest.fixture(scope="session")
def metaworld_eval(tmp_path_factory):
    """Two button-press-v3 expert evaluation trajectories."""
    return build_eval_split(tmp_path_factory.mktemp("metaworld") / "eval", "metaworld", "button-press-v3", 2)


def marked_copy(root, split: str, tmp_path_factory):
    """A copy of the dataset at `root` whose metadata says it is `split`."""
    copy = shutil.copytree(root, tmp_path_factory.mktemp("metaworld") / split)
    episodes = pd.read_parquet(copy / EPISODES_FILE).assign(split=split)
    episodes.to_parquet(copy / EPISODES_FILE, index=False)
    return copy


@pytest.fixture(scope="session")
def metaworld_marked_train(metaworld_eval, tmp_path_factory):
    """A copy of `metaworld_eval` whose metadata says it is a training split."""
    return marked_copy(metaworld_eval, "train", tmp_path_factory)


@pytest.fixture(scope="session")
def robosuite_eval(tmp_path_factory):
    """One stack expert evaluation trajectory."""
    return build_eval_split(tmp_path_factory.mktemp("robosuite") / "eval", "robosuite", "stack", 1)


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory):
    """`make(action_dim, image_size=64)`: a saved tiny slot_mpc checkpoint (random weights, planner `none`)."""

    def make(action_dim: int, image_size: int = 64):
        path = tmp_path_factory.mktemp(f"checkpoint_{action_dim}_{image_size}")
        config = tiny_config(planner="none", image_size=image_size)
        config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (action_dim,))}
        policy = SlotMPCPolicy(config)
        policy.trained_stages[:] = True
        policy.save_pretrained(path)
        for processor in make_slot_mpc_pre_post_processors(config):
            processor.save_pretrained(path)
        return path

    return make

"""Tiny build settings shared by the dataset-builder tests."""

import pytest

from dataset_builders import rollout
from dataset_builders.build import build
from dataset_builders.config import BuildConfig

# name -> (suite, task, kind, episodes, episode length for random data)
TINY_BUILDS = {
    "metaworld_random": ("metaworld", "button-press-v3", "random", 2, 20),
    "metaworld_expert": ("metaworld", "lever-pull-v3", "expert", 2, None),
    "stack_random": ("robosuite", "stack", "random", 2, 10),
    "stack_expert": ("robosuite", "stack", "expert", 1, None),
    "square_random": ("robosuite", "square_d1", "random", 1, 10),
    "square_expert": ("robosuite", "square_d1", "expert", 1, None),
}


def tiny_config(root, name: str, **overrides) -> BuildConfig:
    suite, task, kind, episodes, length = TINY_BUILDS[name]
    settings = {"suite": suite, "task": task, "kind": kind, "root": root, "episodes": episodes, "workers": 1}
    return BuildConfig(**{**settings, "episode_length": length, **overrides})


def interrupted_build(config: BuildConfig, monkeypatch) -> list[int]:
    """Runs `build(config)` until its second rollout, which raises KeyboardInterrupt; from then on, rollouts run
    normally. Returns the list into which every later rollout appends its seed."""
    real_rollout = rollout.rollout_episode
    seeds = []

    def interrupt_the_second(*args, **kwargs):
        seeds.append(args[2])
        if len(seeds) == 2:
            raise KeyboardInterrupt("simulated interruption")
        return real_rollout(*args, **kwargs)

    monkeypatch.setattr(rollout, "rollout_episode", interrupt_the_second)
    with pytest.raises(KeyboardInterrupt):
        build(config)
    seeds.clear()
    monkeypatch.setattr(
        rollout, "rollout_episode", lambda *a, **k: seeds.append(a[2]) or real_rollout(*a, **k)
    )
    return seeds

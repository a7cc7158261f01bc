"""Tiny build settings shared by the dataset-builder tests."""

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

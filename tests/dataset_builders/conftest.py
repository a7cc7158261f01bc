"""Tiny datasets built once per session by the real builder (in-process, real simulators, real LeRobotDatasets).

HF_HUB_OFFLINE and MUJOCO_GL are set by tests/conftest.py.
"""

import pytest

from dataset_builders import rollout
from dataset_builders.build import build
from tests.dataset_builders.helpers import tiny_config


@pytest.fixture(scope="session")
def tiny_datasets(tmp_path_factory):
    """name -> (config, summary) of each build in `TINY_BUILDS`, built lazily and kept for the session."""
    base = tmp_path_factory.mktemp("tiny_datasets")
    built = {}

    def get(name: str):
        if name not in built:
            config = tiny_config(base / name, name)
            built[name] = config, build(config)
        return built[name]

    yield get
    rollout.close_simulators()

"""LeRobot's policy conventions (its tests/policies/test_policies.py) for both policies, built by LeRobot's own
factories from a dataset whose one camera is a square 84x84 `observation.images.laptop`; and a robot-like
observation run through the saved checkpoint the way lerobot-rollout runs it."""

import copy

import numpy as np
import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies import make_policy, make_pre_post_processors
from lerobot.policies.utils import prepare_observation_for_inference
from PIL import Image

from lerobot_slotmpc import GCBCConfig, SlotMPCConfig, SlotMPCPolicy

from .helpers import TINY, write_synthetic_dataset

CAMERA = "observation.images.laptop"
GOAL = "observation.images.goal"
CONFIGS = {
    "slot_mpc": lambda: SlotMPCConfig(**TINY, stage="dynamics", device="cpu", push_to_hub=False),
    "gcbc": lambda: GCBCConfig(
        encoder_channels=4, hidden_dim=16, goal_horizon=16, device="cpu", push_to_hub=False
    ),
}


@pytest.fixture(scope="module")
def laptop_dataset(tmp_path_factory) -> LeRobotDataset:
    root = write_synthetic_dataset(
        tmp_path_factory.mktemp("laptop") / "data", episodes=1, size=84, camera=CAMERA
    )
    return LeRobotDataset("local/synthetic", root=root)


def built(policy_type: str, dataset: LeRobotDataset):
    """A policy and its processors, made by LeRobot's factories from the dataset as lerobot-train makes them."""
    config = CONFIGS[policy_type]()
    policy = make_policy(config, ds_meta=dataset.meta)
    if policy_type == "slot_mpc":
        policy.trained_stages[:] = True  # planning needs every stage
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    return policy, preprocessor, postprocessor


def training_batch(config, dataset: LeRobotDataset) -> dict:
    windows = LeRobotDataset(
        dataset.repo_id, root=dataset.root, delta_timestamps=resolve_delta_timestamps(config, dataset.meta)
    )
    return next(iter(torch.utils.data.DataLoader(windows, batch_size=2)))


def assert_unchanged(batch: dict, before: dict) -> None:
    assert batch.keys() == before.keys()
    for key, value in batch.items():
        if isinstance(value, torch.Tensor):
            torch.testing.assert_close(value, before[key], rtol=0, atol=0)
        else:
            assert value == before[key]


@pytest.mark.parametrize("policy_type", list(CONFIGS))
def test_forward_and_select_action_leave_the_batch_unchanged(policy_type, laptop_dataset):
    policy, preprocessor, _ = built(policy_type, laptop_dataset)
    assert policy.config.image_key == CAMERA
    batch = preprocessor(training_batch(policy.config, laptop_dataset))
    assert batch[CAMERA].shape[-2:] == (64, 64)
    before = copy.deepcopy(batch)
    loss, _ = policy.train()(batch)
    loss.backward()
    assert_unchanged(batch, before)
    observation = preprocessor({CAMERA: torch.rand(3, 84, 84), GOAL: torch.rand(3, 84, 84)})
    before = copy.deepcopy(observation)
    action = policy.eval().select_action(observation)
    assert action.shape == (1, 4)
    assert_unchanged(observation, before)


@pytest.mark.parametrize("policy_type", list(CONFIGS))
def test_save_load_is_exact(policy_type, laptop_dataset, tmp_path):
    policy, preprocessor, _ = built(policy_type, laptop_dataset)
    policy.save_pretrained(tmp_path)
    assert [path.name for path in tmp_path.glob("*.safetensors")] == ["model.safetensors"]
    loaded = type(policy).from_pretrained(tmp_path)
    assert loaded.config.image_key == CAMERA
    state, loaded_state = policy.state_dict(), loaded.state_dict()
    assert state.keys() == loaded_state.keys()
    for key, value in state.items():
        torch.testing.assert_close(loaded_state[key], value, rtol=0, atol=0)
    observation = preprocessor({CAMERA: torch.rand(3, 84, 84), GOAL: torch.rand(3, 84, 84)})
    torch.testing.assert_close(
        loaded.eval().select_action(observation), policy.eval().select_action(observation), rtol=0, atol=0
    )


def test_a_robot_observation_runs_through_prepare_observation_for_inference_and_the_saved_processors(
    laptop_dataset, tmp_path
):
    policy, preprocessor, postprocessor = built("slot_mpc", laptop_dataset)
    checkpoint = tmp_path / "checkpoint"
    for part in (policy, preprocessor, postprocessor):
        part.save_pretrained(checkpoint)
    rng = np.random.default_rng(0)
    goal = tmp_path / "goal.jpg"  # taken with the robot's camera, at its resolution
    Image.fromarray(rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)).save(goal)

    # What lerobot-rollout does with --policy.path, --policy.goal_image and --rename_map.
    config = PreTrainedConfig.from_pretrained(checkpoint)
    config.goal_image = str(goal)
    deployed = SlotMPCPolicy.from_pretrained(checkpoint, config=config).eval()
    preprocessor, postprocessor = make_pre_post_processors(
        config,
        pretrained_path=checkpoint,
        preprocessor_overrides={
            "device_processor": {"device": "cpu"},
            "rename_observations_processor": {"rename_map": {"observation.images.front": CAMERA}},
        },
    )
    for _ in range(2):  # the second tick plans from the slots tracked in the first
        robot_observation = {
            "observation.images.front": rng.integers(0, 256, (480, 640, 3), dtype=np.uint8),
            "observation.state": rng.normal(size=6).astype(np.float32),
        }
        batch = prepare_observation_for_inference(
            robot_observation, torch.device("cpu"), task="Press the button.", robot_type="so100_follower"
        )
        with torch.inference_mode():
            action = postprocessor(deployed.select_action(preprocessor(batch)))
        assert action.shape == (1, 4) and torch.isfinite(action).all()
        assert action.abs().max() <= 1.0

"""The GC-BC baseline: hindsight goal relabelling, fitting, and training with the real lerobot-train."""

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_slotmpc import GCBCConfig, GCBCPolicy
from lerobot_slotmpc.config_errors import ConfigError
from lerobot_slotmpc.modeling_gcbc import hindsight_goals

from .helpers import ACTION_DIM, checkpoint, lerobot_train, random_observation, write_synthetic_dataset

TINY_GCBC = {"encoder_channels": 4, "hidden_dim": 16, "goal_horizon": 8, "goal_stride": 4}


def tiny_gcbc(**overrides) -> GCBCPolicy:
    config = GCBCConfig(**{**TINY_GCBC, "device": "cpu", "push_to_hub": False, **overrides})
    config.input_features = {"observation.image": PolicyFeature(FeatureType.VISUAL, (3, 64, 64))}
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (ACTION_DIM,))}
    return GCBCPolicy(config)


def test_goal_window_is_the_current_frame_then_every_stride_up_to_the_horizon():
    assert GCBCConfig(goal_horizon=96, goal_stride=8).observation_delta_indices == [0, *range(8, 97, 8)]
    with pytest.raises(ConfigError, match="goal_stride"):
        GCBCConfig(goal_horizon=4, goal_stride=8)


def test_hindsight_goals_are_drawn_from_later_frames_only_and_cover_them_all():
    # Frame k of every window is filled with the value k, so a goal's value says which frame it came from.
    frames = torch.arange(5.0).view(1, 5, 1, 1, 1).expand(4000, 5, 3, 2, 2)
    picked = hindsight_goals(frames, torch.Generator().manual_seed(0))[:, 0, 0, 0]
    counts = torch.bincount(picked.long(), minlength=5)
    assert counts[0] == 0
    assert all(900 < count < 1100 for count in counts[1:])


def test_gcbc_fits_a_fixed_batch():
    torch.manual_seed(0)
    policy = tiny_gcbc().train()
    generator = torch.Generator().manual_seed(1)
    window = len(policy.config.observation_delta_indices)
    batch = {
        "observation.image": torch.rand(8, window, 3, 64, 64, generator=generator),
        "action": torch.rand(8, ACTION_DIM, generator=generator) * 2 - 1,
    }
    batch["observation.image"][:, 2:] = batch["observation.image"][:, 1:2]  # one goal per sample
    optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
    first = policy(batch)[0].item()
    for _ in range(150):
        loss, _ = policy(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert loss.item() < 0.1 * first


def test_actions_stay_within_bounds_and_a_missing_goal_is_a_clear_error():
    policy = tiny_gcbc(action_low=-0.01, action_high=0.01).eval()
    action = policy.select_action(random_observation())
    assert action.shape == (2, ACTION_DIM) and action.abs().max() <= 0.01
    observation = random_observation()
    del observation["observation.images.goal"]
    with pytest.raises(KeyError, match="needs the goal image under 'observation.images.goal'"):
        policy.select_action(observation)


def test_short_training_window_is_a_clear_error():
    policy = tiny_gcbc()
    with pytest.raises(ValueError, match="windows of 3 frames"):
        policy({"observation.image": torch.rand(2, 3, 64, 64), "action": torch.zeros(2, ACTION_DIM)})


@pytest.mark.slow
def test_lerobot_train_trains_gcbc_and_the_checkpoint_acts(tmp_path):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=10)
    args = ["--policy.type=gcbc", "--policy.push_to_hub=false"]
    args += [f"--policy.{key}={value}" for key, value in TINY_GCBC.items()]
    result = lerobot_train(tmp_path / "out", root, *args, steps=2)
    assert result.returncode == 0, result.stderr[-3000:]
    policy = GCBCPolicy.from_pretrained(checkpoint(tmp_path / "out")).eval()
    assert policy.config.goal_horizon == TINY_GCBC["goal_horizon"]
    assert policy.select_action(random_observation()).shape == (2, ACTION_DIM)

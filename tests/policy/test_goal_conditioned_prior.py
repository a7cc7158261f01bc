"""A prior that reads the goal's slots too (policy_goal_conditioned): its training goal is each frame's episode's
last frame, parsed as select_action parses goal images, and every planner hands it the goal's slots."""

import pytest
import torch
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_slotmpc.configuration_slot_mpc import EPISODE_END
from lerobot_slotmpc.modeling_slot_mpc import parse_goal

from .helpers import random_observation, tiny_config, trained_policy, write_synthetic_dataset
from .test_policy import training_batch

GOAL_CONDITIONED = {"policy_goal_conditioned": True, "goal_tracking_steps": 2}


def test_its_training_samples_end_with_the_episodes_last_frame(tmp_path):
    config = tiny_config(stage="policy", policy_frames=2, **GOAL_CONDITIONED)
    assert config.observation_delta_indices == [0, 1, EPISODE_END]
    assert config.drop_n_last_frames == 1  # as without the goal frame
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=6)
    plain = LeRobotDataset("local/synthetic", root=root)
    windows = LeRobotDataset(
        "local/synthetic", root=root, delta_timestamps=resolve_delta_timestamps(config, plain.meta)
    )
    sample = windows[7]["observation.image"]  # the second episode's second frame, of frames 6-11
    frames = [plain[index]["observation.image"] for index in (7, 8, 11)]
    torch.testing.assert_close(sample, torch.stack(frames), rtol=0, atol=0)


@pytest.mark.parametrize("steps", [2, 0])
def test_it_learns_from_each_step_with_the_goal_parsed_from_that_steps_slots(steps):
    config = GOAL_CONDITIONED | {"goal_tracking_steps": steps}
    policy = trained_policy(stage="policy", policy_frames=2, **config).train()
    batch = training_batch(policy.config)
    loss, _ = policy(batch)
    frames, goal = batch["observation.image"][:, :-1], batch["observation.image"][:, -1]
    with torch.no_grad():
        slots = policy.scene.encode_video(frames)
        goals = torch.stack([parse_goal(policy.scene, goal, slots[:, t], steps) for t in range(2)], dim=1)
        expected = (policy.prior(slots, goals) - batch["action"]).pow(2).mean()
        without_goal = (policy.prior(slots, slots) - batch["action"]).pow(2).mean()
    assert loss.item() == pytest.approx(expected.item(), rel=1e-5)
    assert loss.item() != pytest.approx(without_goal.item(), rel=1e-3)


@pytest.mark.parametrize("goal_conditioned", [True, False])
def test_the_prior_alone_acts_toward_the_goal_image_only_when_goal_conditioned(goal_conditioned):
    policy = trained_policy(planner="none", policy_goal_conditioned=goal_conditioned, goal_tracking_steps=2)
    observation = random_observation()
    first = policy.select_action(observation)
    policy.reset()
    other_goal = observation | {"observation.images.goal": random_observation(seed=1)["observation.image"]}
    changed = (policy.select_action(other_goal) - first).abs().max()
    # Any change shows the goal reaches the action (without it the action is bit for bit the same); at
    # random initialisation the change is small (2e-5 to 1.4e-3 over 40 seeds), so no threshold above zero.
    assert changed > 0 if goal_conditioned else changed == 0


@pytest.mark.parametrize("planner", ["gradient", "mppi"])
def test_the_planners_start_from_the_prior_toward_the_goal(planner):
    policy = trained_policy(planner=planner, **GOAL_CONDITIONED)
    observation = random_observation()
    policy.select_action(observation)
    slots, goal_slots = policy._slots, policy._goal_slots
    initial = policy.planner.initial_plan(slots, goal_slots).actions
    torch.testing.assert_close(initial[:, 0], policy.planner.clip(policy.prior(slots, goal_slots)))
    actions = policy.select_action(observation)
    assert actions.shape == (2, 4) and torch.isfinite(actions).all()


def test_a_goal_conditioned_prior_without_goal_slots_says_so():
    policy = trained_policy(**GOAL_CONDITIONED)
    with pytest.raises(ValueError, match="goal-conditioned: pass the goal's slots"):
        policy.prior(torch.rand(2, 4, policy.scene.slot_dim))

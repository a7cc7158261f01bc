"""Slots in the tracking state select_action has them: training clips burnt in, goals tracked from the
current slots."""

from dataclasses import replace

import pytest
import torch

from lerobot_slotmpc.modeling_slot_mpc import parse_goal, track_episode

from .helpers import random_observation, trained_policy
from .test_policy import training_batch

BURN_IN = 2


@pytest.mark.parametrize("stage", ["dynamics", "policy"])
def test_burn_in_frames_come_before_the_clip(stage):
    policy = trained_policy(stage=stage, slot_burn_in=BURN_IN)
    plain = trained_policy(stage=stage).config.observation_delta_indices
    assert policy.config.observation_delta_indices == [-BURN_IN, -1, *plain]
    assert trained_policy(stage="savi", slot_burn_in=BURN_IN).config.observation_delta_indices == list(
        range(policy.config.savi_frames)
    )


def test_dynamics_learns_from_slots_tracked_through_the_burn_in():
    policy = trained_policy(stage="dynamics", slot_burn_in=BURN_IN).train()
    batch = training_batch(policy.config)
    _, info = policy(batch)
    with torch.no_grad():
        slots = policy.scene.encode_video(batch["observation.image"])[:, BURN_IN:]
        predicted = policy.dynamics.rollout(slots[:, 0], batch["action"])
    assert info["slot_loss"] == pytest.approx((predicted - slots[:, 1:]).pow(2).mean().item(), rel=1e-5)
    cold = slots[:, 0] - policy.scene.encode_frame(batch["observation.image"][:, BURN_IN])
    assert cold.abs().max() > 1e-3  # the burn-in changed the seed slots


def test_burn_in_frames_are_never_targets():
    policy = trained_policy(stage="dynamics", slot_burn_in=BURN_IN).train()
    batch = training_batch(policy.config)
    loss, _ = policy(batch)
    batch["observation.image_is_pad"][:, :BURN_IN] = True  # as at an episode's start
    torch.testing.assert_close(policy(batch)[0], loss, rtol=0, atol=0)
    batch["observation.image_is_pad"][:, BURN_IN + 1] = True  # the first target padded no longer counts
    assert policy(batch)[0] != loss


def test_an_episode_starts_from_its_first_frame_parsed_one_plus_burn_in_times():
    policy = trained_policy(planner="none", slot_burn_in=BURN_IN)
    observation = random_observation()
    policy.select_action(observation)
    still = observation["observation.image"][:, None].expand(-1, 1 + BURN_IN, -1, -1, -1)
    torch.testing.assert_close(policy._slots, policy.scene.encode_video(still)[:, -1])
    frames = torch.rand(2, 4, 3, 64, 64)
    tracked = track_episode(policy.scene, frames, policy.config)
    torch.testing.assert_close(
        tracked[:, 0], policy.scene.encode_video(frames[:, :1].expand_as(still))[:, -1]
    )
    torch.testing.assert_close(tracked[:, -1], policy.scene.encode_frame(frames[:, -1], tracked[:, -2]))


def test_a_tracking_window_parses_each_step_from_its_last_frames_as_training_clips_are():
    window = 1 + BURN_IN
    policy = trained_policy(planner="none", slot_burn_in=BURN_IN, slot_tracking_window=window)
    frames = torch.rand(2, 5, 3, 64, 64)
    goal = random_observation()["observation.images.goal"]
    seen = []
    for t in range(frames.shape[1]):
        policy.select_action({"observation.image": frames[:, t], "observation.images.goal": goal})
        seen.append(policy._slots)
    # the first step as without a window: its frame repeated 1 + burn-in times; later, the last frames only
    from_the_start = replace(policy.config, slot_tracking_window=0)
    torch.testing.assert_close(seen[0], track_episode(policy.scene, frames[:, :1], from_the_start)[:, 0])
    torch.testing.assert_close(seen[1], policy.scene.encode_video(frames[:, [0, 0, 1]])[:, -1])
    torch.testing.assert_close(seen[4], policy.scene.encode_video(frames[:, 2:5])[:, -1])
    torch.testing.assert_close(torch.stack(seen, 1), track_episode(policy.scene, frames, policy.config))
    tracked_on = track_episode(policy.scene, frames, from_the_start)[:, 4]
    assert (seen[4] - tracked_on).abs().max() > 1e-4  # not the slots tracked from the episode's start
    policy.reset()
    policy.select_action({"observation.image": frames[:, 3], "observation.images.goal": goal})
    torch.testing.assert_close(policy._slots, policy.scene.track_still(frames[:, 3], window))  # a new episode


def test_a_window_of_one_parses_every_frame_on_its_own_as_the_prior_learns_from_one_frame_samples():
    policy = trained_policy(planner="none", slot_tracking_window=1, policy_frames=1, stage="policy")
    for seed in (0, 1):
        observation = random_observation(seed=seed)
        policy.select_action(observation)
        torch.testing.assert_close(policy._slots, policy.scene.encode_frame(observation["observation.image"]))
    batch = training_batch(policy.config)  # policy_frames=1: one frame a sample
    loss, _ = policy(batch)
    with torch.no_grad():
        actions = policy.prior(policy.scene.encode_frame(batch["observation.image"][:, 0]))
    assert loss.item() == pytest.approx((actions - batch["action"][:, 0]).pow(2).mean().item(), rel=1e-5)


def test_goal_tracked_from_the_current_slots_every_step():
    policy = trained_policy(planner="none", goal_tracking_steps=3)
    observation = random_observation()
    policy.select_action(observation)
    goal = observation["observation.images.goal"]
    expected = policy.scene.encode_video(goal[:, None].expand(-1, 3, -1, -1, -1), policy._slots)[:, -1]
    torch.testing.assert_close(policy._goal_slots, expected)
    first_goal_slots = policy._goal_slots
    policy.select_action(random_observation(seed=1) | {"observation.images.goal": goal})
    assert not torch.equal(policy._goal_slots, first_goal_slots)  # re-tracked from the new slots
    torch.testing.assert_close(
        parse_goal(policy.scene, goal, policy._slots, 0), policy.scene.encode_frame(goal)
    )

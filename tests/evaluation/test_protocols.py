"""Seed -> episode mapping of the two protocols and DINO-WM's state-distance success."""

import numpy as np
import pytest

from lerobot_slotmpc.evaluation.protocols import EpisodeSpec, reached_state, select_episode


def test_full_protocol_maps_consecutive_seeds_to_distinct_whole_trajectories():
    steps = [30, 40, 50]
    episodes = [select_episode(seed, steps, "full", 25) for seed in range(1000, 1003)]
    assert episodes == [EpisodeSpec(1, 0, 40), EpisodeSpec(2, 0, 50), EpisodeSpec(0, 0, 30)]


def test_dino_wm_subtrajectories_are_seeded_and_fit_their_trajectory():
    steps = [10, 60, 30]
    for seed in range(50):
        episode = select_episode(seed, steps, "dino_wm", 25)
        assert episode == select_episode(seed, steps, "dino_wm", 25)
        assert episode.trajectory in (1, 2)  # trajectory 0 is too short
        assert episode.start >= 0 and episode.end == episode.start + 25 <= steps[episode.trajectory]
    assert len({select_episode(seed, steps, "dino_wm", 25).start for seed in range(50)}) > 5


def test_dino_wm_without_a_long_enough_trajectory_is_a_clear_error():
    with pytest.raises(ValueError, match="no evaluation trajectory has 50 steps"):
        select_episode(0, [10, 20], "dino_wm", 50)


def test_state_distance_thresholds_per_suite():
    goal = np.zeros(3)
    assert reached_state(np.array([0.2, 0.0, 0.0]), goal, "metaworld")
    assert not reached_state(np.array([0.2, 0.3, 0.0]), goal, "metaworld")
    assert reached_state(np.array([0.6, 0.6, 0.0]), goal, "robosuite")
    assert not reached_state(np.array([0.6, 0.6, 0.6]), goal, "robosuite")

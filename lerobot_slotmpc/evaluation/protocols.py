"""Evaluation protocols: which part of which evaluation trajectory a seed selects, and what counts as success.

- ``full`` (the paper's): the whole trajectory. The episode starts from its first state, the goal is its final
  frame, and success is the simulator's own task success.
- ``dino_wm`` (DINO-WM's): a sub-trajectory of ``subtrajectory_length`` steps. The episode starts from the state
  at its first step, the goal is the frame at its last step, and success is reaching a system state within
  `STATE_DISTANCE_THRESHOLDS` (Euclidean distance) of the goal's.

Seed -> episode: the trajectory is ``eligible[seed % len(eligible)]``, where ``eligible`` lists, in dataset
order, the trajectories long enough for the protocol (all of them for ``full``). lerobot-eval gives episode ``i``
the seed ``--seed + i``, so with the default ``--seed=1000`` and 50 (or 200) evaluation trajectories, episode
``i`` replays trajectory ``i``, and any run of consecutive seeds covers distinct trajectories until it wraps.
For ``dino_wm`` the sub-trajectory's first step is drawn uniformly from ``numpy.random.default_rng(seed)``.
"""

from dataclasses import dataclass

import numpy as np

PROTOCOLS = ("full", "dino_wm")
STATE_DISTANCE_THRESHOLDS = {"metaworld": 0.3, "robosuite": 1.0}


@dataclass(frozen=True)
class EpisodeSpec:
    """An evaluation episode: start from step `start` of trajectory `trajectory`, reach the frame of step `end`."""

    trajectory: int
    start: int
    end: int


def select_episode(seed: int, num_steps: list[int], protocol: str, subtrajectory_length: int) -> EpisodeSpec:
    """The episode of `seed`, given each evaluation trajectory's number of steps (actions)."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; choose one of {list(PROTOCOLS)}")
    if protocol == "full":
        trajectory = seed % len(num_steps)
        return EpisodeSpec(trajectory, 0, num_steps[trajectory])
    if subtrajectory_length < 1:
        raise ValueError(f"subtrajectory_length must be at least 1, got {subtrajectory_length}")
    eligible = [i for i, steps in enumerate(num_steps) if steps >= subtrajectory_length]
    if not eligible:
        raise ValueError(
            f"no evaluation trajectory has {subtrajectory_length} steps (the longest has {max(num_steps)}); "
            "choose a shorter --env.subtrajectory_length"
        )
    trajectory = eligible[seed % len(eligible)]
    start = int(np.random.default_rng(seed).integers(num_steps[trajectory] - subtrajectory_length + 1))
    return EpisodeSpec(trajectory, start, start + subtrajectory_length)


def reached_state(state: np.ndarray, goal_state: np.ndarray, suite: str) -> bool:
    """DINO-WM's success test: the system state is within the suite's threshold of the goal system state."""
    return bool(np.linalg.norm(state - goal_state) < STATE_DISTANCE_THRESHOLDS[suite])

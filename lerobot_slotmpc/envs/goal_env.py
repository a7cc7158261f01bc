"""The goal-conditioned evaluation environment behind the `slotmpc_metaworld` / `slotmpc_robosuite` env types.

Each `reset(seed)` starts the evaluation episode that `lerobot_slotmpc.evaluation.protocols.select_episode`
assigns to the seed: the simulator is restored to the recorded start state of one evaluation trajectory (and,
for a DINO-WM sub-trajectory, the recorded actions are replayed up to its first step). Observations are

    {"pixels": {"frame": current frame, "goal": goal frame}}    (uint8, H x W x 3, upright)

rendered by the same `Simulator` (camera, size, orientation) that recorded the datasets; the goal is the
trajectory's recorded frame at the episode's last step. `info["is_success"]` is the simulator's task success
(``full``) or DINO-WM's state-distance test (``dino_wm``); the episode ends at the first success or after
`_max_episode_steps` steps. The simulator, and with it the OpenGL context, is created on first use, inside the
process (e.g. an AsyncVectorEnv worker) that steps it.
"""

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_slotmpc.envs import Simulator, make_simulator
from lerobot_slotmpc.evaluation.protocols import EpisodeSpec, reached_state, select_episode
from lerobot_slotmpc.evaluation.trajectories import EvaluationTrajectories

RENDER_SCALE = 4  # rollout videos: current frame and goal side by side, each upscaled by this factor


class GoalConditionedEnv(gym.Env):
    """Reach the goal image of an evaluation trajectory from its start state."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        suite: str,
        task: str,
        dataset_root: str,
        protocol: str = "full",
        subtrajectory_length: int = 25,
        episode_length: int | None = None,
    ):
        super().__init__()
        self.suite, self.task = suite, task
        self.protocol, self.subtrajectory_length = protocol, subtrajectory_length
        self.trajectories = EvaluationTrajectories(dataset_root, suite, task)
        self.task_description = self.trajectories.description
        self.metadata = {**self.metadata, "render_fps": self.trajectories.fps}
        self.render_mode = "rgb_array"
        size = self.trajectories.image_size
        image = spaces.Box(0, 255, (size, size, 3), np.uint8)
        self.observation_space = spaces.Dict({"pixels": spaces.Dict({"frame": image, "goal": image})})
        self.action_space = spaces.Box(-1.0, 1.0, (self.trajectories.action_dim,), np.float32)
        self._episode_length = episode_length
        self._sim: Simulator | None = None
        self._unseeded_resets = 0
        self._frame = self._goal = np.zeros((size, size, 3), np.uint8)
        self._goal_state: np.ndarray | None = None
        self._steps = 0
        self.episode: EpisodeSpec | None = None

    def _simulator(self) -> Simulator:
        if self._sim is None:
            self._sim = make_simulator(self.suite, self.task, self.trajectories.image_size)
        return self._sim

    @property
    def _max_episode_steps(self) -> int:
        """`episode_length`, else the simulator's episode limit (``full``) or twice the sub-trajectory."""
        if self._episode_length is not None:
            return self._episode_length
        if self.protocol == "dino_wm":
            return 2 * self.subtrajectory_length
        return self._simulator().max_episode_steps

    def _observation(self) -> dict:
        return {"pixels": {"frame": self._frame, "goal": self._goal}}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:  # e.g. a vector env's autoreset: move on to the next episode
            seed = self._unseeded_resets
            self._unseeded_resets += 1
        self.episode = select_episode(
            seed, self.trajectories.num_steps, self.protocol, self.subtrajectory_length
        )
        trajectory = self.trajectories.trajectory(self.episode.trajectory)
        sim = self._simulator()
        if self.episode.start + self._max_episode_steps > sim.max_episode_steps:
            raise ValueError(
                f"{self._max_episode_steps} steps after {self.episode.start} replayed ones exceed the "
                f"{sim.max_episode_steps}-step episode limit of {self.task}: lower --env.episode_length"
            )
        self._frame = sim.restore(trajectory.seed, trajectory.start_state)
        for action in trajectory.actions[: self.episode.start]:
            self._frame = sim.step(action)[0]
        self._goal = self.trajectories.frame(self.episode.trajectory, self.episode.end)
        if self.protocol == "dino_wm":
            self._goal_state = self.trajectories.system_state(self.episode.trajectory, self.episode.end)
        self._steps = 0
        return self._observation(), {"is_success": False}

    def step(self, action: np.ndarray):
        if self.episode is None:
            raise RuntimeError("call reset() before step()")
        self._frame, reward, success, _ = self._simulator().step(np.asarray(action, dtype=np.float32))
        if self.protocol == "dino_wm":
            success = reached_state(self._simulator().system_state(), self._goal_state, self.suite)
        self._steps += 1
        truncated = self._steps >= self._max_episode_steps
        return self._observation(), reward, success, truncated, {"is_success": success}

    def render(self) -> np.ndarray:
        """The current frame and the goal side by side (separated by a white bar), upscaled for videos."""
        bar = np.full((self._frame.shape[0], 1, 3), 255, np.uint8)
        image = np.concatenate([self._frame, bar, self._goal], axis=1)
        return image.repeat(RENDER_SCALE, axis=0).repeat(RENDER_SCALE, axis=1)

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None

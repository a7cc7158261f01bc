"""Rolling out one episode in a simulator, and the worker-side cache of finished episodes.

Frame ``t`` of an episode is the observation before action ``t``; ``rewards[t]`` and ``successes[t]`` are the
outcome of that action (LeRobot's ``next.*`` convention). Random episodes have a fixed length. Expert
episodes end once the task has stayed solved for `POST_SUCCESS_STEPS` steps, or earlier at the last solved
step when it stops being solved; the last two steps are always solved ones, so the last frame shows the
finished task (it serves as the goal image). Expert episodes fail at the simulator's `max_episode_steps`.
With masks, ``object_ids[t]`` is `Simulator.object_ids()` of frame ``t``: the same camera, size and orientation.
"""

import json
import multiprocessing.util
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from dataset_builders.config import POST_SUCCESS_STEPS
from lerobot_slotmpc.envs import make_expert, make_explorer, make_simulator
from lerobot_slotmpc.envs.simulators import Simulator

MOVED_THRESHOLD = 0.01  # metres an object must be displaced for an episode to count as touching it
_SOLVED_FRAME = 2  # solved steps in a row after which the current frame shows the solved task


@dataclass
class Episode:
    seed: int
    success: bool  # expert: solved at the end; random: solved at any step
    object_moved: bool
    start_state: np.ndarray  # `Simulator.get_state()` right after reset
    frames: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0, 3), np.uint8))
    object_ids: np.ndarray = field(
        default_factory=lambda: np.zeros((0, 0, 0), np.uint8)
    )  # (T, S, S) or empty
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.float32))
    actions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.float32))
    rewards: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    successes: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    info: dict = field(default_factory=dict)  # simulator facts the dataset needs: fps, task description...

    def __len__(self) -> int:
        return len(self.actions)

    def without_frames(self) -> "Episode":
        """The episode's summary, all that is kept of a failed expert attempt."""
        return Episode(self.seed, self.success, self.object_moved, self.start_state, info=self.info)


def rollout_episode(sim: Simulator, kind: str, seed: int, length: int | None, masks: bool = False) -> Episode:
    """Runs one random (`length` steps) or expert episode from `seed`, recording object masks if `masks`."""
    if length is not None and length > sim.max_episode_steps:
        raise ValueError(
            f"episode length {length} exceeds {sim.suite}'s limit of {sim.max_episode_steps} steps"
        )
    object_ids = sim.object_ids if masks else lambda: None
    frame = sim.reset(seed)
    ids = object_ids()
    start_state = sim.get_state()
    start_objects = sim.object_positions()
    policy = make_explorer(sim, np.random.default_rng(seed)) if kind == "random" else make_expert(sim)
    steps = length or sim.max_episode_steps
    frames, masks_of_frames, states, actions, rewards, successes = [], [], [], [], [], []
    moved, solved_steps = 0.0, 0
    for _ in range(steps):
        action = policy()
        state = sim.system_state()
        next_frame, reward, success, _ = sim.step(action)
        next_ids = object_ids()
        moved = max(moved, float(np.linalg.norm(sim.object_positions() - start_objects, axis=1).max()))
        if kind == "expert" and solved_steps >= _SOLVED_FRAME and not success:
            break  # solved, then lost again (Meta-World's lever swings through its goal): end while solved
        frames.append(frame)
        masks_of_frames.append(ids)
        states.append(state)
        actions.append(action)
        rewards.append(reward)
        successes.append(success)
        frame, ids = next_frame, next_ids
        solved_steps = solved_steps + 1 if success else 0
        if kind == "expert" and solved_steps > POST_SUCCESS_STEPS[sim.suite]:
            break
    solved = solved_steps >= _SOLVED_FRAME if kind == "expert" else any(successes)
    return Episode(
        seed=seed,
        success=bool(solved),
        object_moved=moved > MOVED_THRESHOLD,
        start_state=start_state,
        frames=np.stack(frames),
        **({"object_ids": np.stack(masks_of_frames)} if masks else {}),
        states=np.stack(states),
        actions=np.stack(actions).astype(np.float32),
        rewards=np.asarray(rewards, np.float32),
        successes=np.asarray(successes, bool),
        info=simulator_info(sim),
    )


def simulator_info(sim: Simulator) -> dict:
    return {
        "fps": sim.fps,
        "description": sim.description,
        "camera": sim.camera,
        "action_dim": sim.action_dim,
        "max_episode_steps": sim.max_episode_steps,
        "object_names": list(sim.object_names),
        "state_names": list(sim.state_names),
    }


class EpisodeCache:
    """Finished episodes of one build, one ``.npz`` per seed, written atomically so a crash never leaves half a file."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)

    def _path(self, seed: int) -> Path:
        return self.directory / f"seed_{seed:08d}.npz"

    def get(self, seed: int) -> Episode | None:
        path = self._path(seed)
        if not path.exists():
            return None
        with np.load(path) as data:
            arrays = {key: data[key] for key in data.files if key != "meta"}
            meta = json.loads(str(data["meta"]))
        return Episode(**meta, **arrays)

    def put(self, episode: Episode) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        arrays = {key: value for key, value in asdict(episode).items() if isinstance(value, np.ndarray)}
        meta = {key: value for key, value in asdict(episode).items() if key not in arrays}
        temporary = self.directory / f"tmp_{self._path(episode.seed).name}"  # np.savez keeps the .npz suffix
        np.savez_compressed(temporary, meta=json.dumps(meta), **arrays)
        os.replace(temporary, self._path(episode.seed))


_SIMULATORS: dict[tuple, Simulator] = {}  # one simulator per worker process and task


def load_or_rollout(
    suite: str, task: str, image_size: int, kind: str, seed: int, length: int | None, masks: bool, cache_dir
):
    """Worker job: the cached episode of `seed`, or a fresh rollout (cached before it is returned)."""
    cache = EpisodeCache(cache_dir)
    episode = cache.get(seed)
    if episode is None:
        key = (suite, task, image_size)
        if key not in _SIMULATORS:
            _SIMULATORS[key] = make_simulator(suite, task, image_size)
        episode = rollout_episode(_SIMULATORS[key], kind, seed, length, masks)
        if kind == "expert" and not episode.success:
            episode = episode.without_frames()
        cache.put(episode)
    return episode


def init_worker() -> None:
    """Pool initializer: close the worker's simulators (and their GL contexts) when the worker exits."""
    multiprocessing.util.Finalize(None, close_simulators, exitpriority=10)


def close_simulators() -> None:
    while _SIMULATORS:
        _SIMULATORS.popitem()[1].close()

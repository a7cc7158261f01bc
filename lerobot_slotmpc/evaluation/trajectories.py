"""Reading recorded trajectories back from local LeRobotDatasets (built by `python -m dataset_builders`)."""

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGE
from torch import Tensor

from dataset_builders import load_episode_metadata

from ..configuration_slot_mpc import SlotMPCConfig
from ..modeling_slot_mpc import SlotMPCPolicy, track_episode
from ..models.blocks import SceneDecoding, SceneModel

HELD_OUT_SPLITS = ("eval", "val")  # never trained on; results are reported on eval
_BATCH = 32  # frames encoded or decoded at once (the decoder works at full resolution per slot)


class EpisodeReader:
    """Whole episodes of a local LeRobotDataset: frames as float (T, 3, H, W) in [0, 1], actions (T, A)."""

    def __init__(self, root: str | Path, image_key: str = OBS_IMAGE):
        self.root = Path(root)
        if not (self.root / "meta" / "info.json").is_file():
            raise FileNotFoundError(
                f"no LeRobotDataset at {self.root} (meta/info.json is missing); build one with "
                "`python -m dataset_builders`"
            )
        self.dataset = LeRobotDataset(f"local/{self.root.name}", root=self.root)
        if image_key not in self.dataset.features:
            raise KeyError(
                f"{self.root} has no '{image_key}' feature; it has {sorted(self.dataset.features)}"
            )
        self.image_key = image_key
        self.image_size = self.dataset.features[image_key]["shape"][0]

    @property
    def num_episodes(self) -> int:
        return self.dataset.meta.total_episodes

    def first_episodes(self, count: int | None) -> int:
        """How many episodes a measurement of the first `count` (None: all) covers; a clear error if out of range."""
        if count is None:
            return self.num_episodes
        if not 0 < count <= self.num_episodes:
            raise ValueError(f"episodes must be in [1, {self.num_episodes}] for {self.root}, got {count}")
        return count

    def length(self, episode: int) -> int:
        return self.dataset.meta.episodes[episode]["length"]

    def require_image_size(self, size: int) -> None:
        """Raise a clear error unless the frames are `size` x `size` (the size a checkpoint expects)."""
        if self.image_size != size:
            raise ValueError(
                f"{self.root} has {self.image_size}x{self.image_size} frames; this checkpoint expects "
                f"{size}x{size}"
            )

    def column(self, episode: int, key: str) -> Tensor:
        """The values of `key` over a whole episode, stacked (T, ...)."""
        bounds = self.dataset.meta.episodes[episode]
        rows = self.dataset.hf_dataset.select_columns(key)
        return torch.stack(rows[bounds["dataset_from_index"] : bounds["dataset_to_index"]][key])

    def item(self, episode: int, step: int, key: str) -> Tensor:
        """Value of `key` at frame `step` of `episode`."""
        index = self.dataset.meta.episodes[episode]["dataset_from_index"] + step
        return self.dataset.hf_dataset.select_columns(key)[index][key]

    def frames(self, episode: int) -> Tensor:
        return self.column(episode, self.image_key)

    def actions(self, episode: int) -> Tensor:
        return self.column(episode, ACTION)


class EncodedEpisodes:
    """The first `episodes` episodes of a dataset (default: all) with their slots from a scene model, both
    tracked recursively through each episode (as `select_action` tracks them with slot_tracking_window 0)
    and encoded afresh frame by frame (as it parses them with a window of 1); given a checkpoint's config
    (`planning`), also as that checkpoint's `select_action` tracks them (its window and burn-in).

    Each episode is encoded once, under a fixed seed per episode, so sampled slot initialisations give the
    same slots on every run and every measurement of the same episodes sees the same slots.
    """

    def __init__(
        self,
        scene: SceneModel,
        reader: EpisodeReader,
        episodes: int | None = None,
        planning: SlotMPCConfig | None = None,
    ):
        self.scene, self.reader, self.count = scene, reader, reader.first_episodes(episodes)
        self.planning = planning
        self.device = next(scene.parameters()).device
        self._slots: dict[int, dict[str, Tensor]] = {}
        self._attention: dict[int, Tensor] = {}

    @classmethod
    def of_policy(cls, policy, root: str | Path, episodes: int | None = None) -> "EncodedEpisodes":
        """A policy's scene model on its own camera feature of the dataset at `root`, which must have the
        checkpoint's image size."""
        reader = EpisodeReader(root, policy.config.image_key)
        reader.require_image_size(policy.config.image_size)
        return cls(policy.scene, reader, episodes, policy.config)

    @classmethod
    def from_arguments(cls, args: argparse.Namespace, purpose: str) -> "EncodedEpisodes":
        """The episodes and the scene model (whose SAVi stage must be trained) of `add_episode_arguments`."""
        policy = SlotMPCPolicy.from_trained(args.policy_path, ("savi",), purpose, args.device)
        return cls.of_policy(policy, args.dataset_root, args.episodes)

    def frames(self, episode: int) -> Tensor:
        return self.reader.frames(episode).to(self.device)

    @torch.no_grad()
    def slots(self, episode: int) -> dict[str, Tensor]:
        """Slots (T, N, D) of one episode: {"tracked": ..., "afresh": ...}, and "planned" given `planning`."""
        if episode not in self._slots:
            frames = self.frames(episode)
            with torch.random.fork_rng():
                torch.manual_seed(episode)
                if hasattr(self.scene, "attend_video"):
                    tracked, attention = self.scene.attend_video(frames[None])
                    self._attention[episode] = attention[0]
                else:
                    tracked = self.scene.encode_video(frames[None])
                self._slots[episode] = {
                    "tracked": tracked[0],
                    "afresh": torch.cat([self.scene.encode_frame(chunk) for chunk in frames.split(_BATCH)]),
                }
                if self.planning is not None:
                    planned = track_episode(self.scene, frames[None], self.planning)
                    self._slots[episode]["planned"] = planned[0]
        return self._slots[episode]

    def attention(self, episode: int) -> Tensor | None:
        """Slot Attention's last assignment (T, N, 1, h, w) while tracking one episode, for scene models with
        Slot Attention (None for others)."""
        self.slots(episode)
        return self._attention.get(episode)


def add_episode_arguments(parser: argparse.ArgumentParser, dataset_help: str) -> None:
    """The command-line arguments of a measurement of a checkpoint's slots on a dataset's episodes."""
    parser.add_argument(
        "--policy-path", required=True, help="a slot_mpc checkpoint (pretrained_model folder)"
    )
    parser.add_argument("--dataset-root", required=True, help=dataset_help)
    parser.add_argument("--episodes", type=int, help="the first N episodes (default: all)")
    parser.add_argument("--device", default="cpu")


@torch.no_grad()
def decoded(scene: SceneModel, slots: Tensor) -> SceneDecoding:
    """The decoding of slots (T, N, D), e.g. its image (T, 3, H, W), decoded in chunks."""
    chunks = [scene.decode(chunk) for chunk in slots.split(_BATCH)]
    return SceneDecoding(*(torch.cat(field) for field in zip(*chunks, strict=True)))


def episode_metadata(root: Path) -> list[dict] | None:
    """`dataset_builders`' per-episode metadata of the dataset at `root`, or None for other datasets."""
    try:
        return load_episode_metadata(root)
    except FileNotFoundError:
        return None


def to_uint8_image(frame: Tensor) -> np.ndarray:
    """A (3, H, W) frame in [0, 1] as the simulator's uint8 (H, W, 3) array (exact for stored PNG frames)."""
    return (frame.permute(1, 2, 0) * 255).round().to(torch.uint8).numpy()


@dataclass(frozen=True)
class Trajectory:
    """What restarting a recorded episode needs: its simulator seed, start state and actions."""

    seed: int
    start_state: np.ndarray
    actions: np.ndarray  # (T, A) float32


class EvaluationTrajectories:
    """The expert trajectories of a held-out split of one task: ``--kind expert --split eval``, or ``--split
    val`` to choose settings on other scenes than the ones results are reported on.

    Frame ``t`` is the observation before action ``t`` (the dataset's convention), so a trajectory with ``T``
    actions has its last frame, which shows the task solved, at step ``T - 1``: `num_steps` counts the steps
    between a trajectory's first and last frames. Any other split, kind or task is refused, so an
    evaluation can never run on training scenes.
    """

    def __init__(self, root: str | Path, suite: str, task: str):
        self.reader = EpisodeReader(root)
        self._episodes = episode_metadata(self.reader.root)
        if self._episodes is None:
            raise FileNotFoundError(
                f"{self.reader.root} has no per-episode metadata (start states): build evaluation data with "
                "`python -m dataset_builders`"
            )
        found = {(e["suite"], e["task"], e["kind"], e["split"]) for e in self._episodes}
        if found not in ({(suite, task, "expert", split)} for split in HELD_OUT_SPLITS):
            described = ", ".join(f"{s}/{t} {k} {p}" for s, t, k, p in sorted(found)) or "no episodes"
            raise ValueError(
                f"{self.reader.root} holds {described}; evaluating {suite}/{task} needs its expert "
                f"evaluation split: `python -m dataset_builders {suite} --task {task} --kind expert "
                "--split eval --root DIR` (or --split val, to choose settings on other scenes)"
            )
        meta = self.reader.dataset.meta
        self.image_size = self.reader.image_size
        self.action_dim = meta.features[ACTION]["shape"][0]
        self.fps = meta.fps
        self.description = str(meta.tasks.index[0])
        self.num_steps = [self.reader.length(i) - 1 for i in range(len(self._episodes))]

    def trajectory(self, index: int) -> Trajectory:
        episode = self._episodes[index]
        return Trajectory(episode["seed"], episode["start_state"], self.reader.actions(index).numpy())

    def frame(self, index: int, step: int) -> np.ndarray:
        """The recorded uint8 (H, W, 3) frame at `step` of trajectory `index`."""
        return to_uint8_image(self.reader.item(index, step, OBS_IMAGE))

    def system_state(self, index: int, step: int) -> np.ndarray:
        """The recorded `Simulator.system_state()` at `step` of trajectory `index`."""
        return self.reader.item(index, step, OBS_ENV_STATE).numpy()

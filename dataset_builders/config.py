"""What to build: the build configuration, its validation, splits and seed ranges, and the paper's defaults.

Every split owns a disjoint range of `SPLIT_SIZE` simulator seeds starting at `SPLIT_OFFSETS[split]`; episode
attempt ``i`` of a build uses seed ``SPLIT_OFFSETS[split] + seed + i``. Random and expert builds of the same
split share a range (the same scenes), while evaluation scenes (split ``eval``) never occur in ``train`` or
``val`` data.

Object masks (`masks`, per frame the id of the object each pixel shows) are recorded by default for the
``eval`` split only, where the decomposition metric reads them; ``masks=True`` records them for any split.
"""

from dataclasses import dataclass
from pathlib import Path

from lerobot_slotmpc.envs.simulators import TASKS

KINDS = ("random", "expert")
SPLITS = ("train", "val", "eval")
SPLIT_SIZE = 1_000_000
SPLIT_OFFSETS = {split: index * SPLIT_SIZE for index, split in enumerate(SPLITS)}

# Episode counts of the paper, per (suite, kind, split).
DEFAULT_EPISODES = {
    ("metaworld", "random", "train"): 9000,
    ("metaworld", "random", "val"): 1000,
    ("metaworld", "expert", "train"): 200,
    ("metaworld", "expert", "eval"): 50,
    ("robosuite", "random", "train"): 9000,
    ("robosuite", "random", "val"): 1000,
    ("robosuite", "expert", "train"): 1800,
    ("robosuite", "expert", "eval"): 200,
}
# Random-exploration episode lengths in steps (Meta-World 1.25 s at 80 Hz, robosuite 2.5 s at 20 Hz).
RANDOM_EPISODE_LENGTH = {"metaworld": 100, "robosuite": 50}
# Expert episodes end once the task has been solved for this many consecutive steps.
POST_SUCCESS_STEPS = {"metaworld": 10, "robosuite": 20}
# An expert build gives up after this many attempts per requested episode (plus a fixed margin).
MAX_ATTEMPTS_PER_EPISODE = 3


@dataclass(frozen=True)
class BuildConfig:
    suite: str
    task: str
    kind: str
    root: Path
    split: str = "train"
    episodes: int | None = None  # None: the paper's default for (suite, kind, split)
    seed: int = 0
    workers: int = 1
    image_size: int = 64
    episode_length: int | None = None  # random episodes only; None: RANDOM_EPISODE_LENGTH[suite]
    push_to_hub: str | None = None
    overwrite: bool = False
    masks: bool | None = None  # None: record object masks for the eval split only

    def __post_init__(self):
        if self.suite not in TASKS:
            raise ValueError(f"unknown suite {self.suite!r}; choose one of {sorted(TASKS)}")
        if self.task not in TASKS[self.suite]:
            raise ValueError(
                f"unknown {self.suite} task {self.task!r}; choose one of {list(TASKS[self.suite])}"
            )
        if self.kind not in KINDS:
            raise ValueError(f"unknown kind {self.kind!r}; choose one of {list(KINDS)}")
        if self.split not in SPLITS:
            raise ValueError(f"unknown split {self.split!r}; choose one of {list(SPLITS)}")
        if self.episodes is None and (self.suite, self.kind, self.split) not in DEFAULT_EPISODES:
            raise ValueError(f"no default episode count for {self.kind} {self.split} data: pass --episodes")
        for name in ("episodes", "workers", "image_size", "episode_length"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ValueError(f"{name.replace('_', '-')} must be a positive integer, got {value}")
        if self.episode_length is not None and self.kind == "expert":
            raise ValueError(
                "episode-length applies to random episodes only (expert episodes end on success)"
            )
        if self.seed < 0 or self.seed + self.max_attempts > SPLIT_SIZE:
            raise ValueError(
                f"seed + attempts must stay within [0, {SPLIT_SIZE}) to keep the splits disjoint"
            )
        object.__setattr__(self, "root", Path(self.root))

    @property
    def records_masks(self) -> bool:
        return self.split == "eval" if self.masks is None else self.masks

    @property
    def num_episodes(self) -> int:
        return self.episodes or DEFAULT_EPISODES[(self.suite, self.kind, self.split)]

    @property
    def max_attempts(self) -> int:
        if self.kind == "random":
            return self.num_episodes
        return MAX_ATTEMPTS_PER_EPISODE * self.num_episodes + 10

    @property
    def length(self) -> int | None:
        """Fixed episode length (random) or None (expert: until success)."""
        if self.kind == "expert":
            return None
        return self.episode_length or RANDOM_EPISODE_LENGTH[self.suite]

    @property
    def repo_id(self) -> str:
        return self.push_to_hub or f"slotmpc/{self.suite}_{self.task}_{self.kind}_{self.split}"

    def seed_of(self, attempt: int) -> int:
        return SPLIT_OFFSETS[self.split] + self.seed + attempt

    def rollout_key(self) -> dict:
        """The settings that determine each episode's content; a resumed build must match them."""
        return {
            "suite": self.suite,
            "task": self.task,
            "kind": self.kind,
            "split": self.split,
            "seed": self.seed,
            "image_size": self.image_size,
            "length": self.length,
            "masks": self.records_masks,
        }

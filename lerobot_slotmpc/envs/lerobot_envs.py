"""LeRobot env types `slotmpc_metaworld` and `slotmpc_robosuite`: goal-conditioned evaluation with lerobot-eval.

    lerobot-eval --policy.path=CKPT --env.type=slotmpc_metaworld --env.task=button-press-v3 \
        --env.dataset_root=DIR [--env.protocol=dino_wm --env.subtrajectory_length=25] [--env.episode_length=N]

DIR is an evaluation split of expert trajectories built by `python -m dataset_builders ... --split eval`.
How the goal image reaches the policy: the env observes ``{"pixels": {"frame": ..., "goal": ...}}``, which
lerobot-eval's `preprocess_observation` turns into the float (B, 3, H, W) images ``observation.images.frame``
and ``observation.images.goal``; the env preprocessor (`get_env_processors`) then renames the first to
``observation.image``, the key the training datasets use, so a checkpoint needs no ``--rename_map``.
Which trajectory (and sub-trajectory) a seed selects: `lerobot_slotmpc.evaluation.protocols`.
"""

from dataclasses import dataclass, field
from typing import ClassVar

import gymnasium as gym
from gymnasium.vector import AutoresetMode
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import FreezeAfterEpisodeEnd
from lerobot.processor import PolicyProcessorPipeline, RenameObservationsProcessorStep
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_IMAGES

from lerobot_slotmpc.envs.simulators import TASKS
from lerobot_slotmpc.evaluation.protocols import PROTOCOLS, select_episode
from lerobot_slotmpc.evaluation.trajectories import EvaluationTrajectories

FRAME_KEY = f"{OBS_IMAGES}.frame"  # what preprocess_observation makes of pixels["frame"]
GOAL_IMAGE_KEY = f"{OBS_IMAGES}.goal"  # what preprocess_observation makes of pixels["goal"]


@dataclass
class SlotMPCEnvConfig(EnvConfig):
    """Shared fields of the slotmpc_* env types; `suite` is fixed by each registered subclass."""

    suite: ClassVar[str]
    dataset_root: str | None = None  # evaluation split of expert trajectories (required)
    protocol: str = "full"  # "full" (the paper's) or "dino_wm" (random sub-trajectories)
    subtrajectory_length: int = 25  # dino_wm only
    # Steps per episode; default: the simulator's episode limit (full) or 2 x subtrajectory_length (dino_wm).
    episode_length: int | None = None
    features: dict[str, PolicyFeature] = field(default_factory=dict)  # filled from the evaluation dataset
    # Keyed like the images lerobot-eval's --eval.recording writes (no "/" allowed in dataset features).
    features_map: dict[str, str] = field(
        default_factory=lambda: {ACTION: ACTION, FRAME_KEY: OBS_IMAGE, GOAL_IMAGE_KEY: GOAL_IMAGE_KEY}
    )

    def __post_init__(self):
        if self.task not in TASKS[self.suite]:
            raise ValueError(
                f"unknown {self.type} task {self.task!r}; choose --env.task from {list(TASKS[self.suite])}"
            )
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"unknown --env.protocol {self.protocol!r}; choose one of {list(PROTOCOLS)}")
        if self.episode_length is not None and self.episode_length < 1:
            raise ValueError(f"--env.episode_length must be at least 1, got {self.episode_length}")
        if self.dataset_root is None:
            raise ValueError(
                f"{self.type} needs evaluation data: pass --env.dataset_root=DIR, built with `python -m "
                f"dataset_builders {self.suite} --task {self.task} --kind expert --split eval --root DIR`"
            )
        trajectories = EvaluationTrajectories(self.dataset_root, self.suite, self.task)
        # Raises now, rather than at the first reset, when no trajectory is long enough for the protocol.
        select_episode(0, trajectories.num_steps, self.protocol, self.subtrajectory_length)
        size = trajectories.image_size
        self.fps = trajectories.fps
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(trajectories.action_dim,)),
            FRAME_KEY: PolicyFeature(type=FeatureType.VISUAL, shape=(size, size, 3)),
            GOAL_IMAGE_KEY: PolicyFeature(type=FeatureType.VISUAL, shape=(size, size, 3)),
        }

    @property
    def gym_kwargs(self) -> dict:
        return {
            "suite": self.suite,
            "task": self.task,
            "dataset_root": self.dataset_root,
            "protocol": self.protocol,
            "subtrajectory_length": self.subtrajectory_length,
            "episode_length": self.episode_length,
        }

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """``{task: {0: VectorEnv}}``: the task names the group (and the results-table row)."""
        from lerobot_slotmpc.envs.goal_env import GoalConditionedEnv

        kwargs = self.gym_kwargs

        def make_env() -> gym.Env:
            # A finished episode is frozen until the next rollout instead of being auto-reset and simulated.
            return FreezeAfterEpisodeEnd(GoalConditionedEnv(**kwargs))

        fns = [make_env] * n_envs
        if use_async_envs and n_envs > 1:
            vec = gym.vector.AsyncVectorEnv(fns, context="forkserver", autoreset_mode=AutoresetMode.NEXT_STEP)
        else:
            vec = gym.vector.SyncVectorEnv(fns, autoreset_mode=AutoresetMode.NEXT_STEP)
        return {self.task: {0: vec}}

    def get_env_processors(self):
        """Rename the current frame to ``observation.image``; the goal stays at ``observation.images.goal``."""
        rename = RenameObservationsProcessorStep(rename_map={FRAME_KEY: OBS_IMAGE})
        return PolicyProcessorPipeline(steps=[rename]), PolicyProcessorPipeline(steps=[])


@EnvConfig.register_subclass("slotmpc_metaworld")
@dataclass
class SlotMPCMetaWorldEnv(SlotMPCEnvConfig):
    """Meta-World tasks (button-press-v3, lever-pull-v3); DINO-WM success threshold 0.3."""

    suite: ClassVar[str] = "metaworld"


@EnvConfig.register_subclass("slotmpc_robosuite")
@dataclass
class SlotMPCRobosuiteEnv(SlotMPCEnvConfig):
    """robosuite tasks (stack, square_d1); DINO-WM success threshold 1.0."""

    suite: ClassVar[str] = "robosuite"

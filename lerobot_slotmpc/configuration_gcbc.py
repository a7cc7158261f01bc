"""Configuration of the goal-conditioned behaviour cloning baseline (`--policy.type=gcbc`)."""

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.optim import AdamConfig

from .config_errors import raised_as_config_errors
from .goal_image import GoalImageConfig


@PreTrainedConfig.register_subclass("gcbc")
@dataclass
class GCBCConfig(GoalImageConfig):
    """GC-BC: a CNN policy given the current frame and a goal image, trained by behaviour cloning.

    Goals are relabelled in hindsight: each training sample takes as its goal a frame `goal_stride`,
    2 * `goal_stride`, ... up to `goal_horizon` steps later in the same episode, drawn uniformly. Offsets
    past the episode's end give its final frame (LeRobot repeats the boundary frame), which is the kind of
    goal an evaluation episode shows. It reads the same datasets and evaluation environments as Slot-MPC.
    """

    encoder_channels: int = 32
    hidden_dim: int = 256
    goal_horizon: int = 96
    goal_stride: int = 8
    lr: float = 3e-4
    grad_clip_norm: float = 10.0

    def __post_init__(self):
        with raised_as_config_errors():
            super().__post_init__()
            if not 1 <= self.goal_stride <= self.goal_horizon:
                raise ValueError(
                    f"goal_stride ({self.goal_stride}) must be between 1 and goal_horizon ({self.goal_horizon})."
                )

    @property
    def goal_offsets(self) -> list[int]:
        """Steps ahead of the current frame from which hindsight goals are drawn."""
        return list(range(self.goal_stride, self.goal_horizon + 1, self.goal_stride))

    @property
    def observation_delta_indices(self) -> list[int]:
        return [0, *self.goal_offsets]

    @property
    def action_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.lr, grad_clip_norm=self.grad_clip_norm)

    def get_scheduler_preset(self) -> None:
        return None

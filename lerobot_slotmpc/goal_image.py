"""What the goal-conditioned policies of this package share: a camera image and a goal image as inputs,
actions in their own bounds, clear errors when an observation does not fit, and a log of time per step."""

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.utils.constants import OBS_IMAGE, OBS_IMAGES
from torch import Tensor


@dataclass
class GoalImageConfig(PreTrainedConfig):
    """Inputs and action scaling of a policy that acts on the current frame toward a goal image."""

    image_key: str = OBS_IMAGE
    goal_image_key: str = f"{OBS_IMAGES}.goal"
    image_size: int = 64
    # Actions are used as they come (in [action_low, action_high]); no dataset statistics are involved,
    # so the scaling is identical whatever dataset a policy (or a training stage) learns from.
    action_low: float = -1.0
    action_high: float = 1.0
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.IDENTITY,
            "ENV": NormalizationMode.IDENTITY,
            "ACTION": NormalizationMode.IDENTITY,
        }
    )

    # When set, select_action appends {"seconds", "batch_size"} per call to this JSON-lines file, e.g.
    # <eval output_dir>/planning_times.jsonl, which `python -m lerobot_slotmpc.evaluation.report` reads.
    planning_log: str | None = None

    def __post_init__(self):
        super().__post_init__()
        if self.normalization_mapping.get("ACTION") is not NormalizationMode.IDENTITY:
            raise ValueError(
                f"{self.type} uses actions in their own units bounded by action_low/action_high; ACTION "
                "normalization must be IDENTITY so the scaling cannot change between datasets."
            )
        if not self.action_low < self.action_high:
            raise ValueError(
                f"action_low ({self.action_low}) must be below action_high ({self.action_high})."
            )

    @property
    def reward_delta_indices(self) -> None:
        return None  # planning and behaviour cloning toward a goal image read no rewards

    def validate_features(self) -> None:
        """Keep only the camera image as input and check it against the configured image size."""
        features = self.input_features or {}
        image = features.get(self.image_key)
        if image is None or image.type is not FeatureType.VISUAL:
            raise ValueError(
                f"Policy '{self.type}' needs the image feature '{self.image_key}', but the inputs are "
                f"{sorted(features)}. Build the dataset with `python -m dataset_builders`, or point "
                "--policy.image_key at the dataset's camera key."
            )
        expected = (3, self.image_size, self.image_size)
        if tuple(image.shape) != expected:
            raise ValueError(
                f"Image feature '{self.image_key}' has shape {tuple(image.shape)} but the model expects "
                f"{expected}. Rebuild the dataset with --image-size {self.image_size} or set "
                f"--policy.image_size={image.shape[-1]}."
            )
        self.input_features = {self.image_key: image}


def observed_images(batch: dict[str, Tensor], config: GoalImageConfig) -> tuple[Tensor, Tensor]:
    """The current frame and the goal image of an observation batch, each (B, 3, S, S) float32 in [0, 1].

    Raises a clear error naming the key and the fix for a missing, mis-shaped, mis-typed, mis-scaled or
    non-finite image, and when the batch does not hold one goal image per current frame.
    """
    frame, goal = (
        _checked_image(batch, key, what, config)
        for key, what in ((config.image_key, "current frame"), (config.goal_image_key, "goal image"))
    )
    if goal.shape[0] != frame.shape[0]:
        raise ValueError(
            f"The observation holds {frame.shape[0]} current frame(s) under '{config.image_key}' but "
            f"{goal.shape[0]} goal image(s) under '{config.goal_image_key}'; give one goal image per batch "
            "element (repeat a shared goal with goal.expand(batch_size, -1, -1, -1))."
        )
    return frame, goal


def _checked_image(batch: dict[str, Tensor], key: str, what: str, config: GoalImageConfig) -> Tensor:
    if key not in batch:
        hint = (
            " Evaluate with --env.type=slotmpc_metaworld or slotmpc_robosuite, which provide it."
            if key == config.goal_image_key
            else ""
        )
        raise KeyError(
            f"Policy '{config.type}' needs the {what} under '{key}', but the observation has "
            f"{sorted(batch)}.{hint}"
        )
    image, size = batch[key], config.image_size
    if not isinstance(image, Tensor) or image.dtype != torch.float32:
        if not isinstance(image, Tensor):
            kind, fix = f"a {type(image).__name__}", "torch.as_tensor(image) (scaled to float32 in [0, 1])"
        else:
            kind, fix = f"a {image.dtype} tensor", "image.float()"
            if image.dtype == torch.uint8:
                fix = "image.float() / 255"
        raise TypeError(
            f"The {what} '{key}' is {kind}; the policy expects a float32 tensor in [0, 1]. Convert it with "
            f"`{fix}` (lerobot-eval's preprocess_observation does this for env observations)."
        )
    expected = (3, size, size)
    if image.ndim != 4 or tuple(image.shape[1:]) != expected:
        channel_last = image.ndim == 4 and tuple(image.shape[1:]) == (size, size, 3)
        fix = (
            "It is channel-last: pass image.permute(0, 3, 1, 2)."
            if channel_last
            else f"Render the environment at {size}x{size} (slotmpc_* envs: build the evaluation dataset "
            f"with --image-size {size})."
        )
        raise ValueError(
            f"The {what} '{key}' has shape {tuple(image.shape)}; this checkpoint expects "
            f"(B, {', '.join(map(str, expected))}), channel-first. {fix}"
        )
    low, high = (bound.item() for bound in torch.aminmax(image))
    if not 0.0 <= low <= high <= 1.0:  # also False for NaN
        if not torch.isfinite(image).all():
            raise ValueError(
                f"The {what} '{key}' contains NaN or inf pixels; pass a finite image (check the camera or "
                "the rendering of this step)."
            )
        fix = " (it looks like [0, 255]: divide by 255)" if 1.0 < high <= 255.0 else ""
        raise ValueError(
            f"The {what} '{key}' has values in [{low:g}, {high:g}]; the policy expects pixels in [0, 1]{fix}."
        )
    return image


def timed_first_action(policy, batch: dict[str, Tensor]) -> Tensor:
    """`select_action` of a goal-image policy: the first action (B, A) of `policy.predict_action_chunk`.

    A non-finite action never leaves: the policy is reset (its tracked state may be poisoned) and a clear
    error raised. With `planning_log` set, the call's seconds are appended to that JSON-lines file.
    """
    start = time.perf_counter()
    action = policy.predict_action_chunk(batch)[:, 0]
    if not torch.isfinite(action).all():
        policy.reset()
        raise RuntimeError(
            f"Policy '{policy.config.type}' computed a non-finite action from finite inputs, so it was not "
            "returned and the policy was reset. Check the checkpoint's weights for NaN or inf (a diverged "
            "training run) and retrain from the last good checkpoint."
        )
    if policy.config.planning_log:
        if action.is_cuda:
            torch.cuda.synchronize(action.device)
        record = {"seconds": time.perf_counter() - start, "batch_size": action.shape[0]}
        log_path = Path(policy.config.planning_log)
        log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(log_path, "a") as log:
            log.write(json.dumps(record) + "\n")
    return action

"""What the goal-conditioned policies of this package share: a camera image and a goal image as inputs,
actions in their own bounds, clear errors when an observation does not fit, and a log of time per step."""

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.utils.constants import OBS_IMAGES
from PIL import Image, UnidentifiedImageError
from torch import Tensor, nn

from .image_processor import square_resize


@dataclass
class GoalImageConfig(PreTrainedConfig):
    """Inputs and action scaling of a policy that acts on the current frame toward a goal image."""

    # The camera the policy reads. None: the dataset's only camera (whatever its name), chosen when the
    # policy is built and saved in the checkpoint's config; with several cameras, name one.
    image_key: str | None = None
    goal_image_key: str = f"{OBS_IMAGES}.goal"
    # Frames and goal images of any size are cropped to a square and resized to image_size by the policy's
    # preprocessor. image_crop: [top, left, height, width] in pixels (a square); None: the centred square.
    image_size: int = 64
    image_crop: list[int] | None = None
    # A PNG or JPEG goal picture (any size, the training camera's view) used for every batch element instead
    # of the observation's goal image, e.g. on a robot or in LeRobot's own envs. Loaded when the policy is built.
    goal_image: str | None = None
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
        """Pick the camera (`image_key`, or the only one) and keep it as the policy's one input feature."""
        features = self.input_features or {}
        cameras = sorted(
            key
            for key, feature in features.items()
            if feature.type is FeatureType.VISUAL and key != self.goal_image_key
        )
        if self.image_key is None and len(cameras) > 1:
            raise ValueError(
                f"Policy '{self.type}' reads one camera, but the inputs have {len(cameras)}: {cameras}. "
                f"Choose one with --policy.image_key={cameras[0]} (or another of them)."
            )
        key = self.image_key or (cameras[0] if cameras else None)
        image = features.get(key)
        if image is None or image.type is not FeatureType.VISUAL:
            wanted = f"the image feature '{key}'" if key else "a camera image (a VISUAL input feature)"
            raise ValueError(
                f"Policy '{self.type}' needs {wanted}, but the inputs are {sorted(features)}. Build the "
                "dataset with `python -m dataset_builders`, or point --policy.image_key at the dataset's camera."
            )
        if len(image.shape) != 3 or image.shape[0] != 3:
            raise ValueError(
                f"Camera '{key}' must hold RGB images (3, H, W), but its shape is {image.shape}."
            )
        self.image_key = key
        self.input_features = {key: image}


class GoalPicture(nn.Module):
    """The goal picture of `config.goal_image`, read and brought to `image_size` once, when the policy is built.

    Calling it on an observation batch returns the batch with that picture as the goal image of every element
    (a shallow copy); without a goal picture the batch comes back as it is.
    """

    def __init__(self, config: GoalImageConfig):
        super().__init__()
        self.key = config.goal_image_key
        self.camera_key = config.image_key
        picture = None if config.goal_image is None else read_goal_picture(config)
        self.register_buffer("picture", picture, persistent=False)

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        if self.picture is None or self.camera_key not in batch:
            return batch
        return {**batch, self.key: self.picture.expand(batch[self.camera_key].shape[0], -1, -1, -1)}


def read_goal_picture(config: GoalImageConfig) -> Tensor:
    """`config.goal_image` as a float (1, 3, S, S) image in [0, 1], cropped and resized like the frames."""
    path = Path(config.goal_image)
    try:
        with Image.open(path) as picture:
            pixels = np.asarray(picture.convert("RGB"))
    except FileNotFoundError:
        raise FileNotFoundError(
            f"--policy.goal_image: no file at '{path}'. Pass the path of a PNG or JPEG goal picture."
        ) from None
    except (UnidentifiedImageError, OSError) as error:
        raise ValueError(
            f"--policy.goal_image: '{path}' cannot be read as an image ({error}); pass a PNG or JPEG file."
        ) from None
    image = torch.from_numpy(pixels.copy()).permute(2, 0, 1)[None].float() / 255
    return square_resize(image, config.image_size, config.image_crop)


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

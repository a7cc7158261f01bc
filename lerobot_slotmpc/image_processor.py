"""Camera frames and goal images of any size brought to the model's square `image_size`.

`square_resize` crops (a configured square box, or the centred square) and resizes with antialiasing.
`SquareImagesProcessorStep` applies it inside a policy's preprocessor, so a checkpoint's
`policy_preprocessor.json` carries it and reloads it (registered with LeRobot's `ProcessorStepRegistry`).
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch.nn.functional as F  # noqa: N812
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    ObservationProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStepRegistry,
    make_default_policy_processor_steps,
    make_policy_processor_pipelines,
)
from torch import Tensor


def crop_box(height: int, width: int, crop: Sequence[int] | None) -> tuple[int, int, int]:
    """(top, left, side) of the square to keep: `crop` = [top, left, height, width], or the centred square."""
    if crop is None:
        side = min(height, width)
        return (height - side) // 2, (width - side) // 2, side
    if len(crop) != 4:
        raise ValueError(f"image_crop must be [top, left, height, width], got {list(crop)}")
    top, left, crop_height, crop_width = crop
    if crop_height != crop_width or crop_height < 1:
        raise ValueError(
            f"image_crop {list(crop)} must be a square (height == width >= 1): the model's images are square."
        )
    if top < 0 or left < 0 or top + crop_height > height or left + crop_width > width:
        raise ValueError(f"image_crop {list(crop)} does not fit in a {height}x{width} image.")
    return top, left, crop_height


def square_resize(images: Tensor, size: int, crop: Sequence[int] | None = None) -> Tensor:
    """Float images (..., C, H, W) -> (..., C, size, size): crop to a square, then an antialiased resize.

    Images that are already `size` x `size` with no configured crop come back untouched (the same tensor).
    """
    height, width = images.shape[-2:]
    top, left, side = crop_box(height, width, crop)
    if (top, left, side, height, width) == (0, 0, size, size, size):
        return images
    square = images[..., top : top + side, left : left + side]
    if side == size:
        return square
    flat = square.reshape(-1, *square.shape[-3:])
    resized = F.interpolate(flat, size=(size, size), mode="bilinear", antialias=True, align_corners=False)
    return resized.reshape(*square.shape[:-2], size, size)


@ProcessorStepRegistry.register("slotmpc_square_images")
@dataclass
class SquareImagesProcessorStep(ObservationProcessorStep):
    """Brings the observation images under `keys` to `size` x `size` with `square_resize` (other keys pass)."""

    keys: list[str]
    size: int
    crop: list[int] | None = None

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        return {
            key: square_resize(value, self.size, self.crop) if key in self.keys else value
            for key, value in observation.items()
        }

    def get_config(self) -> dict[str, Any]:
        return {"keys": list(self.keys), "size": self.size, "crop": self.crop}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        observed = features.get(PipelineFeatureType.OBSERVATION, {})
        resized = {
            key: PolicyFeature(feature.type, (feature.shape[0], self.size, self.size))
            if key in self.keys
            else feature
            for key, feature in observed.items()
        }
        return {**features, PipelineFeatureType.OBSERVATION: resized}


def make_goal_image_pre_post_processors(
    config, dataset_stats: dict[str, dict[str, Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """LeRobot's default pipelines with the camera and goal images squared after the device step.

    Preprocessor: rename, batch, device, square images, normalize; postprocessor: unnormalize, back to CPU.
    `config` is a `GoalImageConfig`; its camera key is resolved first (`validate_features`).
    """
    config.validate_features()
    steps = make_default_policy_processor_steps(config, dataset_stats)
    square = SquareImagesProcessorStep(
        keys=[config.image_key, config.goal_image_key], size=config.image_size, crop=config.image_crop
    )
    return make_policy_processor_pipelines(
        input_steps=[
            steps.rename_observations,
            steps.add_batch_dim,
            steps.to_device,
            square,
            steps.normalize,
        ],
        output_steps=[steps.unnormalize, steps.to_cpu],
    )

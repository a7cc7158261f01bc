"""Any single camera under any name and at any size: the key a policy reads, the square-image preprocessor
step a checkpoint carries, and goal pictures read from a file."""

import json

import numpy as np
import pytest
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import PolicyProcessorPipeline
from PIL import Image

from lerobot_slotmpc import GCBCConfig, GCBCPolicy, SlotMPCPolicy, make_slot_mpc_pre_post_processors
from lerobot_slotmpc.image_processor import SquareImagesProcessorStep, square_resize

from .helpers import random_observation, tiny_config, trained_policy

GOAL = "observation.images.goal"


def cameras(*keys: str, size: int = 64) -> dict[str, PolicyFeature]:
    return {key: PolicyFeature(FeatureType.VISUAL, (3, size, size)) for key in keys}


def gcbc_config(**overrides) -> GCBCConfig:
    config = GCBCConfig(encoder_channels=4, hidden_dim=16, device="cpu", push_to_hub=False, **overrides)
    config.input_features = cameras("observation.image")
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (4,))}
    return config


def goal_picture(path, height=120, width=160, seed=0):
    pixels = np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)
    Image.fromarray(pixels).save(path)
    return torch.from_numpy(pixels).permute(2, 0, 1)[None].float() / 255


# --- Which camera -------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "camera", ["observation.images.cam", "observation.images.laptop", "observation.image"]
)
def test_both_policies_read_the_only_camera_whatever_its_name_and_save_it(camera, tmp_path):
    inputs = {**cameras(camera, GOAL, size=96), "observation.state": PolicyFeature(FeatureType.STATE, (6,))}
    for config, policy_class in ((tiny_config(), SlotMPCPolicy), (gcbc_config(), GCBCPolicy)):
        config.input_features = dict(inputs)
        policy = policy_class(config)
        assert policy.config.image_key == camera
        assert list(policy.config.input_features) == [camera]
        policy.save_pretrained(tmp_path / policy.name)
        saved = json.loads((tmp_path / policy.name / "config.json").read_text())
        assert saved["image_key"] == camera


def test_several_cameras_are_a_clear_error_naming_image_key():
    config = gcbc_config()
    config.input_features = cameras("observation.images.wrist", "observation.images.front", GOAL)
    with pytest.raises(ValueError) as error:
        GCBCPolicy(config)
    message = str(error.value)
    assert (
        "reads one camera, but the inputs have 2: ['observation.images.front', 'observation.images.wrist']"
        in (message)
    )
    assert "--policy.image_key=observation.images.front" in message


def test_image_key_chooses_among_several_cameras():
    config = gcbc_config(image_key="observation.images.wrist")
    config.input_features = cameras("observation.images.wrist", "observation.images.front")
    assert list(GCBCPolicy(config).config.input_features) == ["observation.images.wrist"]


def test_an_image_key_the_dataset_lacks_is_a_clear_error():
    config = gcbc_config(image_key="observation.images.top")
    with pytest.raises(
        ValueError, match="needs the image feature 'observation.images.top', but the inputs are"
    ):
        GCBCPolicy(config)


# --- Any image size -----------------------------------------------------------------------------------------
def test_frames_of_the_model_size_pass_untouched():
    frames = torch.rand(2, 5, 3, 64, 64)
    assert square_resize(frames, 64) is frames
    preprocessor, _ = make_slot_mpc_pre_post_processors(tiny_config())
    observation = random_observation()
    processed = preprocessor(observation)
    for key in observation:
        assert torch.equal(processed[key], observation[key])


def test_frames_of_any_shape_are_centre_cropped_then_resized_with_antialiasing():
    frames = torch.rand(1, 3, 480, 640)
    expected = F.interpolate(frames[..., 80:560], size=(64, 64), mode="bilinear", antialias=True)
    torch.testing.assert_close(square_resize(frames, 64), expected, rtol=0, atol=0)
    clips = torch.rand(2, 3, 3, 96, 72)  # (B, T, C, H, W) training windows, portrait
    torch.testing.assert_close(
        square_resize(clips, 64)[1, 2], square_resize(clips[1, 2, None, :, 12:84], 64)[0]
    )
    checkerboard = (torch.arange(512)[:, None] + torch.arange(512)).remainder(2).float().expand(1, 3, -1, -1)
    assert square_resize(checkerboard, 64).std() < 0.01  # averaged, not aliased into stripes


def test_a_configured_crop_is_used_and_checked():
    frames = torch.rand(1, 3, 200, 300)
    expected = square_resize(frames[..., 10:110, 20:120], 64)
    torch.testing.assert_close(square_resize(frames, 64, [10, 20, 100, 100]), expected, rtol=0, atol=0)
    with pytest.raises(ValueError, match="must be a square"):
        square_resize(frames, 64, [0, 0, 100, 120])
    with pytest.raises(ValueError, match=r"image_crop \[150, 0, 100, 100\] does not fit in a 200x300 image"):
        square_resize(frames, 64, [150, 0, 100, 100])


def test_the_saved_preprocessor_carries_the_square_step_and_reloads_it(tmp_path):
    preprocessor, _ = make_slot_mpc_pre_post_processors(tiny_config(image_size=32))
    preprocessor.save_pretrained(tmp_path)
    steps = json.loads((tmp_path / "policy_preprocessor.json").read_text())["steps"]
    (square,) = [step for step in steps if step.get("registry_name") == "slotmpc_square_images"]
    assert square["config"] == {"keys": ["observation.image", GOAL], "size": 32, "crop": None}
    reloaded = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    observation = {"observation.image": torch.rand(1, 3, 480, 480), GOAL: torch.rand(1, 3, 300, 400)}
    processed = reloaded(observation)
    assert processed["observation.image"].shape == processed[GOAL].shape == (1, 3, 32, 32)
    for key, image in preprocessor(observation).items():
        torch.testing.assert_close(processed[key], image, rtol=0, atol=0)


def test_the_square_step_reports_the_shapes_it_makes():
    step = SquareImagesProcessorStep(keys=["observation.images.front"], size=64)
    state = PolicyFeature(FeatureType.STATE, (6,))
    features = {
        PipelineFeatureType.OBSERVATION: {
            "observation.images.front": PolicyFeature(FeatureType.VISUAL, (3, 480, 640)),
            "observation.state": state,
        }
    }
    observed = step.transform_features(features)[PipelineFeatureType.OBSERVATION]
    assert observed == {
        "observation.images.front": PolicyFeature(FeatureType.VISUAL, (3, 64, 64)),
        "observation.state": state,
    }


# --- Goal pictures from a file ------------------------------------------------------------------------------
def test_a_missing_or_unreadable_goal_picture_fails_when_the_policy_is_built(tmp_path):
    with pytest.raises(FileNotFoundError, match="--policy.goal_image: no file at"):
        GCBCPolicy(gcbc_config(goal_image=str(tmp_path / "missing.png")))
    (tmp_path / "notes.png").write_text("not a picture")
    with pytest.raises(ValueError, match="cannot be read as an image"):
        SlotMPCPolicy(tiny_config(goal_image=str(tmp_path / "notes.png")))


def build(policy_name: str, **overrides) -> GCBCPolicy | SlotMPCPolicy:
    if policy_name == "gcbc":
        return GCBCPolicy(gcbc_config(**overrides)).eval()
    return trained_policy(planner="none", **overrides)


@pytest.mark.parametrize("policy_name", ["gcbc", "slot_mpc"])
def test_the_goal_picture_is_every_elements_goal_resized_like_the_frames(policy_name, tmp_path):
    picture = goal_picture(tmp_path / "goal.png")
    with_file = build(policy_name, goal_image=str(tmp_path / "goal.png"))
    without = build(policy_name)
    without.load_state_dict(with_file.state_dict())
    observation = random_observation(batch=3)  # its own goal image is replaced by the picture
    given = {**observation, GOAL: square_resize(picture, 64).expand(3, -1, -1, -1)}
    torch.testing.assert_close(with_file.select_action(observation), without.select_action(given))

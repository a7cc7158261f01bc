"""Real `lerobot-train` runs of the three stages, chained through --policy.path, on a synthetic dataset whose
one camera is LeRobot-style `observation.images.cam` at 96x96 (the model sees 64x64)."""

import pytest
import torch
from lerobot.policies import make_pre_post_processors

from lerobot_slotmpc import SlotMPCPolicy

from .helpers import (
    checkpoint,
    lerobot_train,
    random_observation,
    tiny_cli_overrides,
    train_from_scratch,
    write_synthetic_dataset,
)

pytestmark = pytest.mark.slow
CAMERA = "observation.images.cam"


@pytest.fixture(scope="module")
def chained_runs(tmp_path_factory):
    """Train savi -> dynamics -> policy for two steps each; returns the output dirs by stage."""
    base = tmp_path_factory.mktemp("chain")
    root = write_synthetic_dataset(base / "data", size=96, camera=CAMERA)
    runs = {}
    previous = ["--policy.type=slot_mpc", "--policy.push_to_hub=false", *tiny_cli_overrides()]
    for stage in ("savi", "dynamics", "policy"):
        runs[stage] = base / stage
        result = lerobot_train(runs[stage], root, *previous, f"--policy.stage={stage}")
        assert result.returncode == 0, result.stderr[-4000:]
        previous = [f"--policy.path={checkpoint(runs[stage])}"]
    return runs


def load(run) -> SlotMPCPolicy:
    return SlotMPCPolicy.from_pretrained(checkpoint(run)).eval()


def test_each_stage_records_what_is_trained(chained_runs):
    assert load(chained_runs["savi"]).trained_stages.tolist() == [True, False, False]
    assert load(chained_runs["dynamics"]).trained_stages.tolist() == [True, True, False]
    assert load(chained_runs["policy"]).trained_stages.tolist() == [True, True, True]


def test_later_stages_keep_earlier_weights(chained_runs):
    savi, dynamics, policy = (load(chained_runs[s]) for s in ("savi", "dynamics", "policy"))
    for a, b in zip(savi.scene.state_dict().values(), policy.scene.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    for a, b in zip(
        dynamics.dynamics.state_dict().values(), policy.dynamics.state_dict().values(), strict=True
    ):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    changed = [
        not torch.equal(a, b)
        for a, b in zip(dynamics.prior.state_dict().values(), policy.prior.state_dict().values(), strict=True)
    ]
    assert any(changed), "the policy stage must train the policy prior"


def test_final_checkpoint_acts_within_bounds(chained_runs):
    policy = load(chained_runs["policy"])
    for planner in ("none", "gradient"):
        policy.config.planner = planner
        policy.reset()
        with torch.inference_mode():
            action = policy.select_action(random_observation(batch=3, camera=CAMERA))
        assert action.shape == (3, 4)
        assert torch.isfinite(action).all()
        assert (action >= policy.config.action_low).all() and (action <= policy.config.action_high).all()


def test_checkpoint_reads_its_camera_and_plans_on_480x480_frames(chained_runs):
    policy = load(chained_runs["policy"])
    assert policy.config.image_key == CAMERA  # chosen as the dataset's only camera, saved with the checkpoint
    preprocessor, _ = make_pre_post_processors(
        policy.config, pretrained_path=checkpoint(chained_runs["policy"])
    )
    generator = torch.Generator().manual_seed(0)
    observation = {
        key: torch.rand(1, 3, 480, 480, generator=generator) for key in (CAMERA, "observation.images.goal")
    }
    with torch.inference_mode():
        action = policy.select_action(preprocessor(observation))
    assert action.shape == (1, 4) and torch.isfinite(action).all()


def test_stage_without_prerequisite_fails_clearly(tmp_path):
    result = train_from_scratch(tmp_path, "--policy.stage=dynamics")
    assert result.returncode != 0
    assert "Training stage 'dynamics' needs trained savi weights" in result.stderr


def test_planning_with_an_untrained_stage_fails_clearly(chained_runs):
    policy = load(chained_runs["dynamics"])
    with pytest.raises(RuntimeError, match="needs trained policy weights"):
        policy.select_action(random_observation(camera=CAMERA))


def test_retraining_a_stage_marks_every_later_stage_untrained(chained_runs, tmp_path):
    root = write_synthetic_dataset(tmp_path / "data", episodes=1, size=96, camera=CAMERA)
    again = tmp_path / "savi_again"
    previous = f"--policy.path={checkpoint(chained_runs['policy'])}"
    result = lerobot_train(again, root, previous, "--policy.stage=savi", steps=1)
    assert result.returncode == 0, result.stderr[-4000:]
    assert "marks the trained dynamics, policy weights untrained" in result.stdout + result.stderr
    policy = load(again)
    assert policy.trained_stages.tolist() == [True, False, False]
    with pytest.raises(RuntimeError, match="needs trained dynamics, policy weights.*Train stage 'dynamics'"):
        policy.select_action(random_observation(camera=CAMERA))

"""PSNR / SSIM of the dynamics model's predicted frames on held-out data."""

import json
import sys

import pytest
import torch

from lerobot_slotmpc import modeling_slot_mpc
from lerobot_slotmpc.evaluation import prediction
from lerobot_slotmpc.evaluation.prediction import SEEDS, evaluate, main, psnr, ssim
from lerobot_slotmpc.evaluation.trajectories import EpisodeReader
from tests.policy.helpers import trained_policy, write_synthetic_dataset


def test_psnr_of_a_known_error():
    target = torch.zeros(2, 3, 16, 16)
    assert psnr(target + 0.1, target) == pytest.approx(torch.tensor([20.0, 20.0]))


def test_ssim_is_one_for_identical_images_and_matches_the_closed_form_for_flat_ones():
    image = torch.rand(2, 3, 32, 32, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(ssim(image, image), torch.ones(2))
    a, b, c1 = 0.2, 0.6, 0.01**2
    flat = ssim(torch.full((1, 3, 16, 16), a), torch.full((1, 3, 16, 16), b))
    assert flat.item() == pytest.approx((2 * a * b + c1) / (a * a + b * b + c1), rel=1e-4)
    assert ssim(image, image.flip(-1)).mean() < 0.5


@pytest.fixture(scope="module")
def held_out(tmp_path_factory):
    return write_synthetic_dataset(tmp_path_factory.mktemp("val") / "data", episodes=2, length=7)


def test_every_frame_after_the_first_is_predicted_once(held_out):
    result = evaluate(trained_policy(), EpisodeReader(held_out), horizon=3)
    assert result["clips"] == 4  # per episode of 7 frames: clips starting at 0 and 3
    for name in ("psnr", "ssim"):
        assert len(result[name]["per_step"]) == 3
        assert result[name]["mean"] == pytest.approx(sum(result[name]["per_step"]) / 3)
    assert -1 <= result["ssim"]["mean"] <= 1


def test_a_dynamics_model_that_predicts_no_motion_scores_as_the_slots_held_still(held_out):
    torch.manual_seed(0)
    policy, reader = trained_policy(), EpisodeReader(held_out)
    head = policy.dynamics.head[1]  # its output is the residual update of the slots
    with torch.no_grad():
        head.bias.fill_(1.0)  # the slots drift at every step
    moving = evaluate(policy, reader, horizon=3)
    with torch.no_grad():
        head.weight.zero_()  # no update: the slots stay as encoded
        head.bias.zero_()
    still = evaluate(policy, reader, horizon=3)
    for name in ("psnr", "slot_error"):
        assert still[name]["per_step"] == pytest.approx(still[f"{name}_held"]["per_step"])
        assert moving[f"{name}_held"]["per_step"] == pytest.approx(still[f"{name}_held"]["per_step"])
        assert moving[name]["per_step"] != pytest.approx(moving[f"{name}_held"]["per_step"])
    assert still["action_effect"] == 0  # the rollout is the same under any actions


@pytest.mark.parametrize("seeds", SEEDS)
def test_a_dynamics_model_exact_under_the_recorded_actions_scores_as_savi_with_action_effect_one(
    held_out, monkeypatch, seeds
):
    policy, reader = trained_policy(), EpisodeReader(held_out)
    tracked = {}

    def keep(slots):  # the tracked slots of a clip or an episode, to replay them as a rollout
        tracked["slots"], tracked["rollouts"] = slots, 0
        return slots

    def encode_video(frames, prev_slots=None):  # clip seeds
        return keep(type(policy.scene).encode_video(policy.scene, frames, prev_slots))

    def track_episode(scene, frames, config):  # episode seeds
        return keep(modeling_slot_mpc.track_episode(scene, frames, config))

    def rollout(seed_slots, actions):  # each episode's first rollout is under the recorded actions
        tracked["rollouts"] += 1
        horizon = actions.shape[1]
        if tracked["rollouts"] > 1:
            return seed_slots[:, None].expand(-1, horizon, -1, -1)
        slots = tracked["slots"]
        replayed = []
        for seed in seed_slots:  # the tracked slots that follow the seed's place in them
            b, t = next(
                (b, t) for b in range(len(slots)) for t in range(slots.shape[1]) if slots[b, t].equal(seed)
            )
            replayed.append(slots[b, t + 1 : t + 1 + horizon])
        return torch.stack(replayed)

    monkeypatch.setattr(policy.scene, "encode_video", encode_video)
    monkeypatch.setattr(prediction, "track_episode", track_episode)
    monkeypatch.setattr(policy.dynamics, "rollout", rollout)
    result = evaluate(policy, reader, horizon=3, seeds=seeds)
    assert result["psnr"]["per_step"] == pytest.approx(result["psnr_savi"]["per_step"])
    assert result["psnr_other_actions"]["per_step"] == pytest.approx(result["psnr_held"]["per_step"])
    assert result["slot_error"]["mean"] == 0
    assert result["action_effect"] == pytest.approx(1.0)


def test_episode_seeds_are_the_slots_tracked_through_the_episode_and_unknown_seeds_are_refused(held_out):
    policy, reader = trained_policy(), EpisodeReader(held_out)
    episode, clip = (evaluate(policy, reader, horizon=3, seeds=seeds) for seeds in ("episode", "clip"))
    # The first clip of each episode starts at its first frame either way; the later ones do not.
    assert episode["slot_error_held"]["mean"] != pytest.approx(clip["slot_error_held"]["mean"])
    assert episode["seeds"] == "episode" and clip["seeds"] == "clip"
    with pytest.raises(ValueError, match="Unknown seeds 'frame': choose one of episode, clip"):
        evaluate(policy, reader, horizon=3, seeds="frame")


def test_cli_reports_metrics_and_says_when_lpips_is_unavailable(held_out, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "lpips", None)  # as on a machine without the package
    checkpoint = tmp_path / "ckpt"
    trained_policy().save_pretrained(checkpoint)
    output = tmp_path / "quality.json"
    args = ["--policy-path", str(checkpoint), "--dataset-root", str(held_out), "--horizon", "2"]
    main([*args, "--json", str(output)])
    out = capsys.readouterr().out
    assert "| step | PSNR | SSIM | PSNR, SAVi reconstruction | PSNR, slots held still |" in out
    assert "| mean |" in out and "Action effect " in out
    assert "6 clips; LPIPS not computed: the `lpips` package is not installed" in out
    result = json.loads(output.read_text())
    assert result["clips"] == 6 and "lpips" not in result


def test_set_tracks_the_slots_as_another_config_would_and_names_a_bad_field(held_out, tmp_path, capsys):
    checkpoint = tmp_path / "ckpt"
    trained_policy().save_pretrained(checkpoint)
    args = ["--policy-path", str(checkpoint), "--dataset-root", str(held_out), "--horizon", "2"]
    results = []
    for settings in ([], ["--set", "slot_tracking_window=2"], ["--set", "slot_burn_in=3"]):
        torch.manual_seed(0)
        main([*args, *settings, "--json", str(tmp_path / "quality.json")])
        results.append(json.loads((tmp_path / "quality.json").read_text()))
    checkpoints, windowed, burnt_in = (result["slot_error_held"]["mean"] for result in results)
    assert windowed != pytest.approx(checkpoints) and burnt_in != pytest.approx(checkpoints)
    assert results[1]["settings"] == {"slot_tracking_window": 2}
    for bad, message in (("slot_windw=2", "a slot_mpc config field"), ("slot_burn_in=-1", "at least 0")):
        with pytest.raises(SystemExit):
            main([*args, "--set", bad])
        assert message in capsys.readouterr().err


def test_training_data_and_other_image_sizes_are_refused(metaworld_marked_train, held_out):
    with pytest.raises(
        ValueError, match="is training data; measure prediction quality on a val or eval split"
    ):
        evaluate(trained_policy(), EpisodeReader(metaworld_marked_train), horizon=2)
    with pytest.raises(ValueError, match="has 64x64 frames; this checkpoint expects 32x32"):
        evaluate(trained_policy(image_size=32), EpisodeReader(held_out), horizon=2)


def test_missing_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no LeRobotDataset"):
        EpisodeReader(tmp_path / "nowhere")

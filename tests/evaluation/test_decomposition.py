"""FG-ARI and mBO of slot masks against object masks: the metric's fixed points, and the CLI on a masked eval split."""

import json

import pytest
import torch
import torch.nn.functional as F  # noqa: N812

from dataset_builders.metadata import MASKS_KEY
from lerobot_slotmpc.evaluation.decomposition import (
    decomposition_metrics,
    fg_ari,
    main,
    mbo,
    object_squared_errors,
)
from lerobot_slotmpc.evaluation.trajectories import EncodedEpisodes, EpisodeReader
from tests.policy.helpers import trained_policy, write_synthetic_dataset


def scene_ids(batch: int = 3, size: int = 16, seed: int = 0) -> torch.Tensor:
    """Object ids (B, S, S): background 0 and three rectangles (ids 1-3) at random places."""
    generator = torch.Generator().manual_seed(seed)
    ids = torch.zeros(batch, size, size, dtype=torch.uint8)
    for frame in ids:
        for object_id in (1, 2, 3):
            y, x = torch.randint(0, size - 5, (2,), generator=generator)
            frame[y : y + 5, x : x + 5] = object_id
    return ids


def masks_of(ids: torch.Tensor, num_slots: int) -> torch.Tensor:
    """Soft slot masks (B, K, S, S) whose argmax gives slot i exactly the pixels of object i."""
    return F.one_hot(ids.long(), num_slots).permute(0, 3, 1, 2).float() * 0.8 + 0.05


def test_perfect_masks_score_one():
    ids = scene_ids()
    masks = masks_of(ids, 5)  # one slot more than objects: an unused slot changes nothing
    torch.testing.assert_close(fg_ari(ids, masks, [0]), torch.ones(3, dtype=torch.float64))
    torch.testing.assert_close(mbo(ids, masks, [0]), torch.ones(3, dtype=torch.float64))


def test_a_permutation_of_the_slots_gives_the_same_scores():
    ids = scene_ids()
    generator = torch.Generator().manual_seed(1)
    noisy = masks_of(ids, 4) + 3 * torch.rand(3, 4, 16, 16, generator=generator)  # an imperfect split
    shuffled = noisy[:, torch.tensor([2, 0, 3, 1])]
    assert fg_ari(ids, noisy, [0]).max() < 0.9 and mbo(ids, noisy, [0]).max() < 0.9
    torch.testing.assert_close(fg_ari(ids, shuffled, [0]), fg_ari(ids, noisy, [0]))
    torch.testing.assert_close(mbo(ids, shuffled, [0]), mbo(ids, noisy, [0]))


def test_uniform_masks_score_chance_and_only_foreground_pixels_count():
    ids = scene_ids()
    uniform = torch.full((3, 4, 16, 16), 0.25)
    torch.testing.assert_close(fg_ari(ids, uniform, [0]), torch.zeros(3, dtype=torch.float64))
    # one slot per object, but the background split between two of them: FG-ARI ignores it, mBO does not
    merged = masks_of(torch.where(ids == 0, torch.arange(ids.numel()).reshape(ids.shape) % 2 + 1, ids), 4)
    torch.testing.assert_close(fg_ari(ids, merged, [0]), torch.ones(3, dtype=torch.float64))
    assert (mbo(ids, merged, [0]) < 1).all()
    assert (mbo(ids, merged, [0, 1, 2]) == 1).all()


def test_masks_that_ignore_the_image_score_as_the_first_frame_s_masks(metaworld_eval, monkeypatch):
    policy = trained_policy()
    scene = policy.scene
    reference = decomposition_metrics(EncodedEpisodes.of_policy(policy, metaworld_eval, 1))
    # these masks follow the image
    assert reference["fg_ari"] != pytest.approx(reference["fg_ari_fixed_masks"])
    attend = scene.attend_frame
    monkeypatch.setattr(
        scene,
        "attend_frame",
        lambda frame, prev_slots=None: (scene.first_slots(len(frame)), attend(frame)[1]),
    )
    static = decomposition_metrics(EncodedEpisodes.of_policy(policy, metaworld_eval, 1))
    for suffix in ("", "_tracked"):
        assert static[f"fg_ari{suffix}"] == pytest.approx(static["fg_ari_fixed_masks"])
        assert static[f"mbo{suffix}"] == pytest.approx(static["mbo_fixed_masks"])
    assert static["fg_ari_fixed_masks"] != pytest.approx(reference["fg_ari_fixed_masks"])


def test_slot_attention_that_assigns_every_object_its_own_slot_scores_one(metaworld_eval, monkeypatch):
    episodes = EncodedEpisodes.of_policy(trained_policy(), metaworld_eval, 1)
    ids = episodes.reader.column(0, MASKS_KEY)
    perfect = F.one_hot(ids.long()).permute(0, 3, 1, 2)[:, :, None].float()  # (T, objects, 1, H, W)
    monkeypatch.setattr(episodes, "attention", lambda episode: perfect)
    result = decomposition_metrics(episodes)
    assert result["fg_ari_attention_tracked"] == pytest.approx(1.0)
    assert result["mbo_attention_tracked"] == pytest.approx(1.0)
    assert result["fg_ari_tracked"] < 0.9  # the decoded masks of the untrained model are not perfect


@pytest.mark.parametrize(("window", "same_as"), [(0, "_tracked"), (1, "")])
def test_planned_slots_are_tracked_as_the_checkpoint_tracks_them(metaworld_eval, window, same_as):
    policy = trained_policy(slot_tracking_window=window, slot_burn_in=0)
    result = decomposition_metrics(EncodedEpisodes.of_policy(policy, metaworld_eval, 1))
    assert result["planning_tracking"] == {"slot_tracking_window": window, "slot_burn_in": 0}
    assert result["fg_ari_tracked"] != pytest.approx(result["fg_ari"])  # the two references differ
    assert result["fg_ari_planned"] == pytest.approx(result[f"fg_ari{same_as}"])
    assert result["mbo_planned"] == pytest.approx(result[f"mbo{same_as}"])


def test_grouped_targets_score_what_learning_them_exactly_would(metaworld_eval):
    # button-press's objects: background, table, robot arm, gripper, button box, button
    each_alone = decomposition_metrics(
        EncodedEpisodes.of_policy(
            trained_policy(num_slots=6, savi_mask_groups=[0, 1, 2, 3, 4, 5]), metaworld_eval, 1
        )
    )
    assert each_alone["fg_ari_targets"] == pytest.approx(1.0)
    assert each_alone["mbo_targets"] == pytest.approx(1.0)
    paired = decomposition_metrics(
        EncodedEpisodes.of_policy(trained_policy(savi_mask_groups=[0, 1, 2, 2, 3, 3]), metaworld_eval, 1)
    )
    ious = paired["per_object_iou_targets"]
    assert ious["background"] == ious["table"] == 1.0
    assert ious["gripper"] < 0.5 < ious["robot arm"] < 1 and ious["button"] < 0.5 < ious["button box"] < 1
    assert paired["mbo_targets"] < 1
    ungrouped = decomposition_metrics(EncodedEpisodes.of_policy(trained_policy(), metaworld_eval, 1))
    assert not any(key.endswith("_targets") for key in ungrouped)


def test_reconstruction_error_is_measured_on_each_object_s_own_pixels():
    ids = scene_ids()
    frames = torch.rand(3, 3, 16, 16, generator=torch.Generator().manual_seed(2))
    missing = frames.clone()
    missing[(ids == 2)[:, None].expand_as(frames)] = 0.0  # a decoder that leaves object 2 out
    sums, pixels = object_squared_errors(missing, frames, ids, 4)
    torch.testing.assert_close(pixels, torch.bincount(ids.flatten().long(), minlength=4).double())
    assert sums[[0, 1, 3]].abs().max() == 0
    torch.testing.assert_close(sums[2] / pixels[2], frames.square().mean(1)[ids == 2].mean().double())


def test_a_dataset_without_masks_names_the_builder_flag(tmp_path):
    root = write_synthetic_dataset(tmp_path / "data", episodes=1, length=3)
    with pytest.raises(ValueError, match=r"has no object masks .*rebuild it with .*--masks"):
        decomposition_metrics(EncodedEpisodes.of_policy(trained_policy(), root))


def test_cli_measures_a_checkpoint_on_a_masked_eval_split(metaworld_eval, tiny_checkpoint, capsys):
    main(["--policy-path", str(tiny_checkpoint(4)), "--dataset-root", str(metaworld_eval), "--episodes", "1"])
    last = capsys.readouterr().out.strip().splitlines()[-1]
    result = json.loads(last)
    assert {"fg_ari", "mbo", "fg_ari_tracked", "mbo_tracked", "per_object_iou", "frames"} <= set(result)
    assert {"fg_ari_fixed_masks", "mbo_fixed_masks", "fg_ari_attention_tracked"} <= set(result)
    assert result["frames"] == EpisodeReader(metaworld_eval).length(0)
    for key in ("fg_ari", "fg_ari_tracked"):
        assert -1 <= result[key] <= 1
    assert {"robot arm", "button", "table"} <= set(result["per_object_iou"])
    for suffix in ("", "_tracked"):
        errors = result[f"reconstruction_error_per_object{suffix}"]
        assert {"robot arm", "button", "table"} <= set(errors) and min(errors.values()) >= 0

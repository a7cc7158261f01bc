"""Slot tracking drift: tracked and afresh encodings of whole episodes, by step."""

import json

import torch

from lerobot_slotmpc.evaluation.tracking import FRACTIONS, episode_drift, main
from lerobot_slotmpc.evaluation.trajectories import EncodedEpisodes
from tests.policy.helpers import trained_policy, write_synthetic_dataset


def test_first_frame_is_the_same_tracked_and_afresh_and_later_frames_differ(tmp_path):
    torch.manual_seed(0)
    root = write_synthetic_dataset(tmp_path / "data", episodes=1, length=5)
    episodes = EncodedEpisodes.of_policy(trained_policy(), root)
    frames = episodes.frames(0)
    drift = episode_drift(episodes.scene, frames, episodes.slots(0))
    assert all(values.shape == (len(frames),) for values in drift.values())
    torch.testing.assert_close(drift["slot_norm_tracked"][0], drift["slot_norm_afresh"][0])
    torch.testing.assert_close(drift["error_tracked"][0], drift["error_afresh"][0])
    assert not torch.allclose(drift["slot_norm_tracked"][1:], drift["slot_norm_afresh"][1:])


def test_cli_prints_values_at_each_fraction_of_the_episodes(tiny_checkpoint, metaworld_eval, capsys):
    main(["--policy-path", str(tiny_checkpoint(4)), "--dataset-root", str(metaworld_eval), "--episodes", "1"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["fractions"] == list(FRACTIONS) and result["episodes"] == 1
    for name in ("slot_norm_tracked", "slot_norm_afresh", "error_tracked", "error_afresh"):
        assert len(result[name]) == len(FRACTIONS) and all(value > 0 for value in result[name])

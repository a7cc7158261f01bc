"""The goal cost along recorded episodes: whether lowering it follows them, from a SAVi checkpoint alone."""

import json

import pytest
import torch

from lerobot_slotmpc import SlotMPCPolicy
from lerobot_slotmpc.evaluation.goal_progress import episode_costs, main, summarize_episode
from lerobot_slotmpc.evaluation.planning_quality import planner_with
from lerobot_slotmpc.evaluation.trajectories import EpisodeReader
from tests.policy.helpers import tiny_config, trained_policy, write_synthetic_dataset


def test_a_falling_cost_is_progress_and_a_rising_one_is_not():
    falling = summarize_episode(torch.arange(9.0, 0.0, -1.0), torch.arange(7.0, 0.0, -1.0))
    assert falling["progress"] == 1 and not falling["rise_at_quarter"]
    assert falling["cost_at"] == [9.0, 7.0, 5.0, 3.0, 1.0] and falling["length"] == 9
    rising = summarize_episode(torch.arange(9.0), torch.arange(2.0, 9.0))
    assert rising["progress"] == 0 and rising["rise_at_quarter"]
    assert summarize_episode(torch.ones(2), torch.ones(0))["progress"] is None  # shorter than the horizon


def test_the_later_cost_is_the_cost_horizon_steps_on_toward_the_same_goal(tmp_path):
    torch.manual_seed(0)
    root = write_synthetic_dataset(tmp_path / "data", episodes=1, length=7)
    frames = EpisodeReader(root).frames(0)
    planner = planner_with(trained_policy(), {"goal_tracking_steps": 0})  # one goal for every step
    now, later = episode_costs(planner, frames, horizon=2)
    assert now.shape == (7,) and later.shape == (5,)
    torch.testing.assert_close(later, now[2:])
    tracked = planner_with(trained_policy(), {"goal_tracking_steps": 2})  # a goal tracked from each step
    assert episode_costs(tracked, frames, horizon=2)[1].shape == (5,)


def test_cli_needs_only_a_savi_and_names_the_stage_the_whitened_cost_needs(tmp_path, capsys):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=6)
    policy = SlotMPCPolicy(tiny_config())
    policy.trained_stages[:] = torch.tensor([True, False, False])
    policy.save_pretrained(tmp_path / "savi")
    main(["--policy-path", str(tmp_path / "savi"), "--dataset-root", str(root), "--horizon", "2"])
    lines = capsys.readouterr().out.strip().splitlines()
    result = json.loads(lines[-1])
    assert lines[-2].startswith("2 episodes, horizon 2: cost lower 2 steps later in")
    assert result["episodes"] == 2 and result["horizon"] == 2 and 0 <= result["progress"] <= 1
    assert [row["length"] for row in result["per_episode"]] == [6, 6]
    assert len(result["median_cost_at"]) == 5 and 0 <= result["rise_at_quarter"] <= 2
    with pytest.raises(RuntimeError, match="needs trained dynamics weights"):
        main(
            [
                "--policy-path",
                str(tmp_path / "savi"),
                "--dataset-root",
                str(root),
                "--set",
                "cost_metric=whitened",
            ]
        )

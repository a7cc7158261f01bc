"""Stages and closest approach read off robosuite's staged rewards."""

import math

import pytest

from lerobot_slotmpc.evaluation.stages import STAGED_REWARDS, format_progress, progress_rows
from tests.evaluation.test_report import write_eval_dir


@pytest.mark.parametrize("task", ["stack", "square_d1"])
@pytest.mark.parametrize("distance", [0.004, 0.05, 0.3])
def test_closest_approach_inverts_the_reaching_term(task, distance):
    staged = STAGED_REWARDS[task]
    reach = staged.reach_scale * (1 - math.tanh(10 * distance))
    assert staged.closest_approach(reach) == pytest.approx(distance)


def test_a_reward_past_the_reaching_stage_holds_no_distance():
    with pytest.raises(ValueError, match="reaches stage grasped"):
        STAGED_REWARDS["stack"].closest_approach(0.2)


def test_progress_counts_stages_and_takes_the_median_approach(tmp_path):
    reach = [0.125 * (1 - math.tanh(10 * d)) for d in (0.02, 0.06, 0.1)]
    rewards = [*reach, 0.26, 0.55]  # three that never grasp, one grasp, one lift
    run = write_eval_dir(tmp_path / "stack", [False] * 5, max_rewards=rewards, task="stack")
    (row,) = progress_rows("prior", run)
    assert row["stages"] == {"grasped": 2, "lifted": 1}
    assert row["median_approach_m"] == pytest.approx(0.02)  # the median of 0, 0, 0.02, 0.06, 0.1
    assert row["mean_reward"] == pytest.approx(sum(rewards) / 5)
    assert "| prior | stack | 0/5 | 2 | 1 | " in format_progress([row])
    assert format_progress([row]).endswith("| 2.0 cm |")


def test_tasks_without_staged_rewards_and_runs_without_rewards_give_no_rows(tmp_path):
    assert progress_rows("x", write_eval_dir(tmp_path / "mw", [True], max_rewards=[4.2])) == []
    assert progress_rows("x", write_eval_dir(tmp_path / "none", [False], task="stack")) == []

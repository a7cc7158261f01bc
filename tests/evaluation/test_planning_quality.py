"""Planning diagnostics: the planner's predicted gain over its initial plan, per setting, and the CLI."""

import json

import pytest
import torch

from lerobot_slotmpc.config_errors import ConfigError
from lerobot_slotmpc.evaluation.planning_quality import (
    main,
    measure,
    planner_with,
    planning_quality,
    summarize,
    toward_recorded,
)
from tests.policy.helpers import random_observation, trained_policy, write_synthetic_dataset


@pytest.fixture
def problems():
    """A tiny policy and the slots and goal slots (3, N, D) of random frames."""
    torch.manual_seed(0)
    policy = trained_policy()
    observation = random_observation(3)
    with torch.no_grad():
        slots, goals = (policy.scene.encode_frame(observation[key]) for key in observation)
    return policy, slots, goals


def test_zero_iterations_change_nothing_and_adam_lowers_the_cost(problems):
    policy, slots, goals = problems
    still = summarize(measure(planner_with(policy, {"gradient_iterations": 0}), slots, goals))
    assert still["action_change_max"] == 0 and still["changed_fraction"] == 0
    assert abs(still["median_reduction"]) < 1e-5 and still["gradient_norm_mean"] > 0
    moved = measure(
        planner_with(policy, {"gradient_optimizer": "adam", "gradient_step_size": 0.2}), slots, goals
    )
    assert (moved["planned_cost"] < 0.9 * moved["initial_cost"]).all()
    torch.testing.assert_close(moved["initial_cost"].median().item(), still["initial_cost"])
    assert summarize(moved)["action_change_mean"] > 0.01 and moved["action_change"].shape == (3, 4)
    assert summarize(moved)["changed_fraction"] == 1


def test_mppi_is_measured_against_the_priors_plan(problems):
    policy, slots, goals = problems
    mppi = measure(planner_with(policy, {"planner": "mppi"}), slots, goals)
    prior = measure(planner_with(policy, {"planner": "none"}), slots, goals)
    assert mppi["action_change"].max() > 0 and prior["action_change"].max() == 0
    assert mppi["planned_cost"].shape == prior["planned_cost"].shape == (3,)


def test_an_unknown_choice_is_refused(problems):
    with pytest.raises(ConfigError, match="Unknown gradient_optimizer 'lbfgs': choose one of sgd, adam"):
        planner_with(problems[0], {"gradient_optimizer": "lbfgs"})


def test_cli_compares_settings_on_held_out_frames(tmp_path, tiny_checkpoint, capsys):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=6)
    settings = [
        "--compare",
        "gradient_iterations=0",
        "--compare",
        "gradient_optimizer=adam,gradient_step_size=0.2",
    ]
    main(
        ["--policy-path", str(tiny_checkpoint(4)), "--dataset-root", str(root), "--steps-per-episode", "2"]
        + ["--set", "planner=gradient", *settings]
    )
    lines = capsys.readouterr().out.strip().splitlines()[-3:]  # after LeRobot's loading message
    result = json.loads(lines[-1])
    assert lines[0].startswith("planner=gradient gradient_iterations=0 [gradient]: cost")
    assert result["problems"] == 4 and result["steps"] == [[0, 2], [0, 2]]
    still, adam = result["settings"]
    assert still["setting"] == {"planner": "gradient", "gradient_iterations": 0}
    assert still["action_change_max"] == 0 and adam["action_change_max"] > 0
    assert adam["median_reduction"] > 0.05 and adam["ms_per_plan"] > 0
    assert still["recorded_cosine_mean"] == 0 and adam["recorded_cosine_mean"] != 0
    assert still["recorded_distance_initial_mean"] == still["recorded_distance_planned_mean"] > 0
    # 6-frame episodes, problems at steps 0 and 2, a horizon of 3: every recorded plan is long enough.
    assert still["recorded_plan_preferred_mean"] in (0, 0.25, 0.5, 0.75, 1)
    # Measured against the prior's plan, which does not depend on the optimiser.
    assert adam["recorded_plan_reduction"] == still["recorded_plan_reduction"] != 0
    assert f"(median reduction {100 * still['recorded_plan_reduction']:.1f}%)" in lines[0]
    # The recorded slots 3 steps on exist for every problem; progress does not depend on the optimiser.
    assert still["recorded_progress_mean"] in (0, 0.25, 0.5, 0.75, 1)
    assert adam["recorded_progress_mean"] == still["recorded_progress_mean"]
    assert adam["recorded_progress_reduction"] == still["recorded_progress_reduction"]
    assert lines[0].endswith(
        f"recorded progress in {100 * still['recorded_progress_mean']:.0f}% "
        f"(median reduction {100 * still['recorded_progress_reduction']:.1f}%)"
    )


def test_a_recorded_plan_is_preferred_where_the_model_predicts_it_nearer_the_goal(problems):
    policy, slots, goals = problems
    adam = planner_with(policy, {"gradient_optimizer": "adam", "gradient_step_size": 0.2})
    with torch.no_grad():
        cheaper = adam.plan(slots, goals)  # planned below 0.9x the prior's cost (the test above)
    recorded = cheaper.clone()
    recorded[2, -1] = torch.nan  # the third problem's episode ends before the horizon
    still = planner_with(policy, {"gradient_iterations": 0})
    measures = measure(still, slots, goals, recorded)
    torch.testing.assert_close(measures["recorded_plan_preferred"][:2], torch.ones(2))
    assert measures["recorded_plan_preferred"][2].isnan()
    assert (measures["recorded_plan_reduction"][:2] > 0.1).all() and measures["recorded_plan_reduction"][
        2
    ].isnan()
    summary = summarize(measures)
    assert summary["recorded_plan_preferred_mean"] == 1
    assert summary["recorded_plan_reduction"] == pytest.approx(measures["recorded_plan_reduction"][:2].mean())
    short = summarize(measure(still, slots, goals, recorded[:, :1]))
    assert short["recorded_plan_preferred_mean"] is None and short["recorded_plan_reduction"] is None


def test_recorded_progress_counts_where_the_episodes_own_later_slots_are_nearer_the_goal(problems):
    policy, slots, goals = problems
    planner = planner_with(policy, {"gradient_iterations": 0})
    later = torch.stack([goals[0], slots[1] + 100.0, torch.full_like(slots[2], torch.nan)])
    recorded_slots = torch.stack([slots] * planner.horizon + [later], dim=1)  # (3, H + 1, N, D)
    measures = measure(planner, slots, goals, recorded_slots=recorded_slots)
    torch.testing.assert_close(measures["recorded_progress"][:2], torch.tensor([1.0, 0.0]))
    assert measures["recorded_progress"][2].isnan() and summarize(measures)["recorded_progress_mean"] == 0.5
    # Reaching the goal removes its whole cost; moving away adds to it.
    reduction = measures["recorded_progress_reduction"]
    assert reduction[0] == pytest.approx(1) and reduction[1] < 0 and reduction[2].isnan()
    assert summarize(measures)["recorded_progress_reduction"] == pytest.approx(reduction[:2].mean().item())
    with pytest.raises(ValueError, match="fewer than 1 \\+ the horizon"):
        measure(planner, slots, goals, recorded_slots=recorded_slots[:, : planner.horizon])


def test_toward_recorded_scores_the_change_of_the_executed_action():
    initial, recorded = torch.zeros(3, 2), torch.tensor([[1.0, 0.0]]).expand(3, 2)
    planned = torch.tensor([[0.5, 0.0], [0.0, 0.5], [0.0, 0.0]])  # toward, across, unchanged
    measures = toward_recorded(initial, planned, recorded)
    torch.testing.assert_close(measures["recorded_cosine"], torch.tensor([1.0, 0.0, 0.0]))
    torch.testing.assert_close(measures["recorded_distance_initial"], torch.ones(3))
    torch.testing.assert_close(measures["recorded_distance_planned"], torch.tensor([0.5, 1.25**0.5, 1.0]))


def test_cli_names_a_bad_setting(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(
            ["--policy-path", str(tmp_path), "--dataset-root", str(tmp_path), "--set", "gradient_stepsize=1"]
        )
    assert "got 'gradient_stepsize=1'" in capsys.readouterr().err


def test_more_episodes_than_the_dataset_holds_is_a_clear_error(tmp_path, problems):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=3)
    with pytest.raises(ValueError, match=r"episodes must be in \[1, 2\]"):
        planning_quality(problems[0], root, [{}], episodes=3)


def test_each_setting_parses_the_goal_as_select_action_would(tmp_path, problems):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=6)
    settings = [{"gradient_iterations": 0}, {"gradient_iterations": 0, "goal_tracking_steps": 3}]
    cold, tracked = planning_quality(problems[0], root, settings, steps_per_episode=2)["settings"]
    assert tracked["initial_cost"] != pytest.approx(cold["initial_cost"])


def test_each_setting_tracks_the_slots_as_select_action_would(tmp_path, problems):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=6)
    settings = [{"planner": "none"}, {"planner": "none", "slot_tracking_window": 2}, {"planner": "none"}]
    settings.append({"planner": "none", "slot_burn_in": 3})  # the first frame parsed 4 times, not once
    from_start, windowed, again, burnt_in = planning_quality(
        problems[0], root, settings, steps_per_episode=3
    )["settings"]
    distance = "recorded_distance_initial_mean"  # the prior's action against the recorded one
    for other in (windowed, burnt_in):
        assert other[distance] != pytest.approx(from_start[distance])
        assert other["initial_cost"] != pytest.approx(from_start["initial_cost"])
    assert (again[distance], again["initial_cost"]) == (from_start[distance], from_start["initial_cost"])

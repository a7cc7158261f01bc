"""The results table: Wilson intervals and reading lerobot-eval's eval_info.json."""

import json

import pytest

from lerobot_slotmpc.evaluation.report import (
    format_paired,
    format_table,
    main,
    paired_rows,
    rows,
    sign_test,
    wilson_interval,
)


@pytest.mark.parametrize(
    ("successes", "n", "expected"),
    [(32, 50, (0.50, 0.76)), (0, 50, (0.00, 0.07)), (50, 50, (0.93, 1.00)), (9, 10, (0.60, 0.98))],
)
def test_wilson_interval_matches_known_values(successes, n, expected):
    low, high = wilson_interval(successes, n)
    assert (round(low, 2), round(high, 2)) == expected


def test_wilson_interval_rejects_impossible_counts():
    with pytest.raises(ValueError):
        wilson_interval(3, 2)
    with pytest.raises(ValueError):
        wilson_interval(0, 0)


def write_eval_dir(
    path, successes, planning_seconds=None, batch_size=1, max_rewards=None, task="button-press-v3"
):
    path.mkdir()
    metrics = {"successes": successes} | ({} if max_rewards is None else {"max_rewards": max_rewards})
    info = {"per_task": [{"task_group": task, "task_id": 0, "metrics": metrics}]}
    (path / "eval_info.json").write_text(json.dumps(info))
    if planning_seconds is not None:
        lines = [json.dumps({"seconds": s, "batch_size": batch_size}) for s in planning_seconds]
        (path / "planning_times.jsonl").write_text("\n".join(lines) + "\n")
    return path


def test_rows_count_successes_and_read_planning_times(tmp_path):
    rewards = [1.0] * 32 + [0.25] * 18
    run = write_eval_dir(tmp_path / "gradient", [True] * 32 + [False] * 18, [0.2, 0.4], max_rewards=rewards)
    (row,) = rows("slot-mpc", run)
    assert (row["task"], row["successes"], row["n"], row["rate"]) == ("button-press-v3", 32, 50, 0.64)
    assert row["planning_ms"] == pytest.approx(300.0)
    assert row["max_reward"] == pytest.approx(0.73)
    assert "| slot-mpc | button-press-v3 | 32/50 | 0.64 | [0.50, 0.76] | 0.73 | 300.0 |" in format_table(
        [row]
    )


def test_batched_planning_calls_are_labelled_with_their_batch(tmp_path):
    run = write_eval_dir(tmp_path / "batched", [True, False], planning_seconds=[0.5, 0.7], batch_size=10)
    (row,) = rows("slot-mpc", run)
    assert (row["planning_ms"], row["planning_batch"]) == (pytest.approx(600.0), 10)
    assert "| 600.0 (calls for 10 envs) |" in format_table([row])


def test_cli_labels_runs_by_directory_and_says_when_planning_time_was_not_recorded(tmp_path, capsys):
    run = write_eval_dir(tmp_path / "prior_only", [True, False])
    main([str(run)])
    assert (
        "| prior_only | button-press-v3 | 1/2 | 0.50 | [0.09, 0.91] | n/a | n/a |" in capsys.readouterr().out
    )


def test_missing_eval_info_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="eval_info.json"):
        rows("x", tmp_path)


@pytest.mark.parametrize(
    ("only_a", "only_b", "expected"), [(0, 0, 1.0), (1, 0, 1.0), (0, 6, 2 / 64), (2, 8, 2 * 56 / 1024)]
)
def test_sign_test_is_the_two_sided_binomial_test_of_the_discordant_episodes(only_a, only_b, expected):
    assert sign_test(only_a, only_b) == pytest.approx(expected)
    assert sign_test(only_b, only_a) == pytest.approx(expected)


def test_paired_rows_count_each_direction_on_the_episodes_both_ran(tmp_path):
    a = write_eval_dir(tmp_path / "a", [True, True, False, False, True, False])
    b = write_eval_dir(tmp_path / "b", [True, False, True, False, False, False])
    (row,) = paired_rows(("A", a), ("B", b))
    assert (row["both"], row["only_a"], row["only_b"], row["neither"]) == (1, 2, 1, 2)
    assert row["p_value"] == pytest.approx(sign_test(2, 1))
    assert row["reward_p_value"] is None  # neither run recorded its rewards
    shorter = write_eval_dir(tmp_path / "c", [False, True])  # the first two episodes of a longer run
    for first, second in ((("A", a), ("C", shorter)), (("C", shorter), ("A", a))):
        (row,) = paired_rows(first, second)
        assert (row["both"], row["only_a"] + row["only_b"], row["neither"]) == (1, 1, 0)


def test_cli_prints_every_paired_table_row_and_rejects_unknown_labels(tmp_path, capsys):
    a = write_eval_dir(tmp_path / "a", [True, False, False])
    b = write_eval_dir(tmp_path / "b", [True, True, True])
    c = write_eval_dir(tmp_path / "c", [False, False, True])
    main(
        [
            f"gradient={a}",
            f"none={b}",
            f"mppi={c}",
            "--paired",
            "gradient",
            "none",
            "--paired",
            "mppi",
            "none",
        ]
    )
    out = capsys.readouterr().out
    assert "| gradient | none | button-press-v3 | 1 | 0 | 2 | 0 | 0.5 | n/a | n/a | n/a |" in out
    assert "| mppi | none | button-press-v3 | 1 | 0 | 2 | 0 | 0.5 | n/a | n/a | n/a |" in out
    with pytest.raises(SystemExit):
        main([f"gradient={a}", "--paired", "gradient", "mppi"])
    assert "not among the runs' labels" in capsys.readouterr().err


def test_paired_rows_compare_highest_rewards_where_neither_run_solves(tmp_path):
    failed = [False] * 7
    a = write_eval_dir(tmp_path / "a", failed, max_rewards=[0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.1])
    b = write_eval_dir(tmp_path / "b", failed, max_rewards=[0.2, 0.2, 0.2, 0.2, 0.2, 0.3, 0.2])
    (row,) = paired_rows(("A", a), ("B", b))
    assert (row["neither"], row["p_value"]) == (7, 1.0)
    assert (row["higher_a"], row["higher_b"]) == (5, 1)  # the tie in episode 6 counts for neither
    assert row["reward_p_value"] == pytest.approx(sign_test(5, 1)) == pytest.approx(14 / 64)
    assert "| 7 | 1 | 5 | 1 | 0.219 |" in format_paired([row])

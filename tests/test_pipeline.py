"""The README's main job, end to end at the smallest sizes: data, three stages, two evaluations, the page;
then comparison rows added to the same run."""

import json
import math
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from lerobot_slotmpc import pipeline
from lerobot_slotmpc.pipeline import (
    REPO,
    ROWS,
    checkpoint_of,
    parse_job,
    run,
    settings_off_paper,
    training_progress,
)

from .policy.helpers import write_synthetic_dataset

TINY_JOB = {
    "--random-episodes": 2,
    "--expert-episodes": 2,
    "--eval-episodes": 1,
    "--episode-length": 3,
    "--savi-steps": 1,
    "--dynamics-steps": 1,
    "--policy-steps": 1,
    "--gcbc-steps": 1,
}


@pytest.mark.slow
@pytest.mark.longest
def test_main_job_runs_end_to_end_and_resumes(tmp_path):
    command = [sys.executable, "-m", "lerobot_slotmpc.pipeline", "--output", str(tmp_path)]
    command += [str(v) for item in TINY_JOB.items() for v in item]
    first = subprocess.run(command, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert "| gradient | button-press-v3 | " in first.stdout and "| none | button-press-v3 | " in first.stdout
    assert "| gradient | none | button-press-v3 | " in first.stdout  # episode by episode, McNemar
    for planner in ("gradient", "none"):
        info = json.loads((tmp_path / "eval" / planner / "eval_info.json").read_text())
        assert info["overall"]["n_episodes"] == 1
    page = (tmp_path / "docs" / "results.md").read_text()
    assert "slot-mpc (gradient)" in page and "policy prior alone" in page
    assert "| slot-mpc (gradient) | policy prior alone | button-press-v3 |" in page
    assert (tmp_path / "docs" / "slots_button-press-v3.png").is_file()
    assert "## Slot decomposition" in page
    # the cpu profile's SAVi learns from simulator masks, and the page says so
    assert "| button-press-v3 | simulator object masks (savi_mask_loss_weight) |" in page
    assert "configs/cpu/button-press-v3, whose settings differ from SlotMPCConfig's defaults in: " in page
    assert json.loads(first.stdout.strip().splitlines()[-1]).keys() >= {"fg_ari_tracked", "mbo_tracked"}

    # Run again with a comparison row: finished steps are skipped, GC-BC is trained on the same data.
    again = subprocess.run([*command, "--rows", "gradient", "none", "gcbc"], capture_output=True, text=True)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert again.stdout.count("[skip]") == 8  # 3 datasets, 3 stages and 2 evaluations; the page is redrawn
    assert "[run ] train gcbc" in again.stdout and "| gcbc | button-press-v3 | " in again.stdout
    labels = [row["label"] for row in json.loads((tmp_path / "manifest.json").read_text())["rows"]]
    assert labels == ["slot-mpc (gradient)", "policy prior alone", "GC-BC"]

    # Nothing new: the page stays as drawn, and the summary is read back from it.
    last = subprocess.run([*command, "--rows", "gradient", "none", "gcbc"], capture_output=True, text=True)
    assert last.returncode == 0, last.stdout[-3000:] + last.stderr[-3000:]
    assert "[run ]" not in last.stdout and "[skip] results page" in last.stdout
    assert last.stdout.strip().splitlines()[-1] == first.stdout.strip().splitlines()[-1]

    # Select the prior among two seeds: the config's own seed is the prior trained above, the other is new.
    selecting = [*command, "--select-seeds", "1000", "2000", "--val-episodes", "1"]
    chosen = subprocess.run(selecting, capture_output=True, text=True, timeout=900)
    assert chosen.returncode == 0, chosen.stdout[-3000:] + chosen.stderr[-3000:]
    assert "[run ] build expert val data" in chosen.stdout and "[skip] train policy:" in chosen.stdout
    assert "[run ] train policy seed 2000" in chosen.stdout
    assert chosen.stdout.count("[run ] validate policy seed") == 2
    page = (tmp_path / "docs" / "results.md").read_text()
    assert "**Seed selection of the policy prior** (`--select-seeds 1000 2000`)" in page
    assert page.count(" | yes |") == 1
    rows = json.loads((tmp_path / "manifest.json").read_text())["rows"]
    prior_training = [row["train_commands"][-1] for row in rows if row["label"] == "slot-mpc (gradient)"][0]
    kept_new = f"--output_dir={tmp_path / 'train' / 'policy_seed2000'}" in prior_training
    assert kept_new == ("| 2000 | " in page.split(" | yes |")[0].splitlines()[-1])
    assert ("[redo] evaluate gradient" in chosen.stdout) == kept_new

    # SAVi's seed selection scores object masks, which that validation split was built without.
    savi = subprocess.run([*command, "--select-savi-seeds", "1000", "2000"], capture_output=True, text=True)
    assert savi.returncode != 0 and "has no object masks" in savi.stderr, savi.stderr[-3000:]
    assert "[run ]" not in savi.stdout and (tmp_path / "data" / "val" / "meta" / "info.json").is_file()


def test_settings_off_the_defaults_are_listed_for_the_page():
    cpu = settings_off_paper(parse_job(["--task", "button-press-v3"])[0])
    assert {"slot_dim=64", "encoder_downsample=2", "goal_tracking_steps=8"} <= set(cpu)
    assert {
        "slot_burn_in=8 (policy stage: 0)",
        "predictor_zero_init_head=True (from the dynamics stage)",
    } <= set(cpu)
    assert {"savi_mask_loss_weight=1.0", "mppi_horizon=8"} <= set(cpu)
    # button-press's validation split chose the paper's planner step, so no planner setting is listed
    assert not any(setting.startswith("gradient_") for setting in cpu)
    paper = settings_off_paper(parse_job(["--profile", "paper", "--task", "button-press-v3"])[0])
    assert not any(setting.startswith(("slot_dim=", "slot_burn_in=")) for setting in paper)


def test_paper_profile_uses_the_paper_sizes_and_the_task_configs():
    job, rows = parse_job(["--profile", "paper", "--task", "stack", "--rows", "all"])
    assert (job.suite, job.configs.relative_to(REPO)) == ("robosuite", Path("configs/stack"))
    assert (job.sizes.random_episodes, job.sizes.expert_episodes, job.sizes.eval_episodes) == (9000, 1800, 50)
    assert job.sizes.savi_steps is None  # the config file's steps
    assert rows == list(ROWS)


def test_every_task_has_cpu_configs_and_a_missing_config_folder_is_a_clear_error(
    monkeypatch, capsys, tmp_path
):
    job, _ = parse_job(["--task", "square_d1"])
    assert (job.suite, job.configs.relative_to(REPO)) == ("robosuite", Path("configs/cpu/square_d1"))
    monkeypatch.setattr(pipeline, "REPO", tmp_path)  # as if installed without the repository's configs
    with pytest.raises(SystemExit):
        parse_job(["--task", "stack"])
    assert "the cpu profile has no configs for stack" in capsys.readouterr().err


def test_evaluation_runs_environments_side_by_side_when_asked(monkeypatch, tmp_path):
    commands = {}
    monkeypatch.setattr(pipeline, "run", lambda name, command, *_, **__: commands.setdefault(name, command))
    for batch, episodes, expected in ((10, 50, 10), (10, 4, 4), (None, 50, 1)):
        argv = ["--output", str(tmp_path), "--eval-episodes", str(episodes)]
        job, _ = parse_job(argv + (["--eval-batch-size", str(batch)] if batch else []))
        commands.clear()
        pipeline.evaluate(job, "gradient", tmp_path / "checkpoint")
        assert f"--eval.batch_size={expected}" in commands["evaluate gradient"]


def test_a_row_can_be_evaluated_on_the_first_episodes_only(monkeypatch, capsys, tmp_path):
    commands = {}
    monkeypatch.setattr(pipeline, "run", lambda name, command, *_, **__: commands.setdefault(name, command))
    argv = ["--output", str(tmp_path), "--eval-episodes", "50", "--eval-batch-size", "10"]
    job, _ = parse_job([*argv, "--row-episodes", "mppi=4"])
    for row in ("mppi", "gradient"):
        pipeline.evaluate(job, row, tmp_path / "checkpoint")
    assert {"--eval.n_episodes=4", "--eval.batch_size=4"} <= set(commands["evaluate mppi"])
    assert {"--eval.n_episodes=50", "--eval.batch_size=10"} <= set(commands["evaluate gradient"])
    for wrong in ("mppi=51", "mppi", "planner=4"):
        with pytest.raises(SystemExit):
            parse_job([*argv, "--row-episodes", wrong])
        assert f"--row-episodes {wrong}: give ROW=N" in capsys.readouterr().err


def test_set_changes_every_slot_mpc_stage_and_is_listed_for_the_page(monkeypatch, capsys, tmp_path):
    commands = {}
    monkeypatch.setattr(pipeline, "run", lambda name, command, *_, **__: commands.setdefault(name, command))
    job, _ = parse_job(["--output", str(tmp_path), "--set", "num_slots=6", "savi_mask_groups=[0,0,1,1,2,3]"])
    for model in ("slot_mpc", "autoencoder", "gcbc"):
        pipeline.train_model(job, model)
    for name in ("train savi", "train dynamics", "train policy", "train autoencoder savi"):
        assert {"--policy.num_slots=6", "--policy.savi_mask_groups=[0,0,1,1,2,3]"} <= set(commands[name])
    assert not any("num_slots" in argument for argument in commands["train gcbc"])
    assert {"num_slots=6", "savi_mask_groups=[0, 0, 1, 1, 2, 3]"} <= set(settings_off_paper(job))
    with pytest.raises(SystemExit):
        parse_job(["--set", "slots=6"])
    assert "--set: expected FIELD=VALUE with a slot_mpc config field as FIELD, got 'slots=6'" in (
        capsys.readouterr().err
    )


def test_training_leaves_its_data_loading_workers_a_core_each(monkeypatch, tmp_path):
    commands = {}
    monkeypatch.setattr(pipeline, "run", lambda name, command, *_, **__: commands.setdefault(name, command))
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(pipeline.os, "cpu_count", lambda: 2)
    job, _ = parse_job(["--output", str(tmp_path)])
    pipeline.train_model(job, "slot_mpc")  # the cpu configs load their data with 2 workers
    for stage in ("savi", "dynamics", "policy"):
        assert commands[f"train {stage}"][:3] == [
            "env",
            "OMP_NUM_THREADS=1",
            str(pipeline.BIN / "lerobot-train"),
        ]
    monkeypatch.setattr(pipeline.os, "cpu_count", lambda: 16)
    assert pipeline.training_threads(job.configs / "savi.yaml") == ["env", "OMP_NUM_THREADS=14"]
    without_workers = tmp_path / "config.yaml"
    without_workers.write_text("num_workers: 0\n")
    assert pipeline.training_threads(without_workers) == []
    monkeypatch.setenv("OMP_NUM_THREADS", "2")  # the user's choice is kept
    assert pipeline.training_threads(job.configs / "savi.yaml") == []


@pytest.mark.slow
def test_a_stopped_training_resumes_from_its_last_checkpoint(monkeypatch, capsys, tmp_path):
    """Stopped between its checkpoints, a stage continues from the last one and ends as an unbroken run."""
    monkeypatch.setattr(pipeline, "CHECKPOINT_EVERY", 1)
    job, _ = parse_job(["--output", str(tmp_path)])
    write_synthetic_dataset(job.data / "expert", episodes=2, length=10)
    job.logs.mkdir()
    small = ("--batch_size=2", "--num_workers=0")
    for name in ("unbroken", "stopped"):
        pipeline.lerobot_train(job, f"train {name}", "gcbc", 2, tmp_path / name, *small)
    # As a run killed after its first checkpoint leaves it: no final checkpoint, no record of the step.
    checkpoints = tmp_path / "stopped" / "checkpoints"
    shutil.rmtree(checkpoints / "000002")
    (checkpoints / "last").unlink()
    (checkpoints / "last").symlink_to("000001")
    (job.logs / "train_stopped.json").unlink()
    assert training_progress(tmp_path / "stopped") == (1, 2)
    capsys.readouterr()

    step = pipeline.lerobot_train(job, "train stopped", "gcbc", 2, tmp_path / "stopped", *small)
    assert "[resume] train stopped from step 1 of 2" in capsys.readouterr().out
    assert training_progress(tmp_path / "stopped") == (2, 2)
    assert step.resumed_from == 1 and "--steps=2" in step.command and "--resume" not in step.command
    assert "resumed" in pipeline.manifest_row("gcbc", [], [step], tmp_path, step)["training_time"]
    unbroken, resumed = (
        load_file(checkpoint_of(tmp_path / n) / "model.safetensors") for n in ("unbroken", "stopped")
    )
    assert unbroken.keys() == resumed.keys()
    for key, weights in unbroken.items():
        torch.testing.assert_close(resumed[key], weights, msg=key)
    # Finished now: a further run skips it.
    pipeline.lerobot_train(job, "train stopped", "gcbc", 2, tmp_path / "stopped", *small)
    assert "[skip] train stopped" in capsys.readouterr().out


def test_an_output_made_outside_the_job_is_not_credited_to_its_command(tmp_path, capsys):
    done = tmp_path / "data" / "info.json"
    done.parent.mkdir()
    done.write_text("{}")  # built by hand, before the job: no record of how
    step = run("build data", ["python", "-m", "dataset_builders", "--workers", "2"], done, tmp_path)
    assert step.command.startswith("python -m dataset_builders --workers 2  # not run: ")
    assert "unrecorded command" in step.command and math.isnan(step.seconds)
    assert f"[skip] build data: {done} exists" in capsys.readouterr().out


def test_select_seeds_keeps_the_candidate_that_solves_most_validation_episodes(monkeypatch, tmp_path):
    """Each model's last stage is trained per seed (the config's own seed where it is trained without
    selection) and validated alone; the most successes win, then the higher reward, then the first seed."""
    validation = {"slot_mpc": {1000: (1, 2.0), 2000: (3, 1.0), 3000: (3, 0.5)}, "gcbc": {1000: (2, 1.0)}}
    validation["gcbc"] |= {2000: (2, 1.0), 3000: (0, 4.0)}
    commands = {}

    def fake_run(name, command, done, logs, **_):
        commands[name] = command
        if name.startswith("validate"):
            model, seed = "gcbc" if "gcbc" in name else "slot_mpc", int(name.split()[-1])
            successes, reward = validation[model][seed]
            metrics = {
                "successes": [True] * successes + [False] * (4 - successes),
                "max_rewards": [reward] * 4,
            }
            done.parent.mkdir(parents=True)
            done.write_text(json.dumps({"per_task": [{"task_group": "lever-pull-v3", "metrics": metrics}]}))
        return pipeline.Step(shlex.join(command), 60.0)

    monkeypatch.setattr(pipeline, "run", fake_run)
    job, _ = parse_job(
        ["--output", str(tmp_path), "--task", "lever-pull-v3", "--select-seeds", "1000", "2000", "3000"]
    )
    prior, gcbc = pipeline.train_model(job, "slot_mpc"), pipeline.train_model(job, "gcbc")

    assert prior.checkpoint == checkpoint_of(tmp_path / "train" / "policy_seed2000")
    assert gcbc.checkpoint == checkpoint_of(tmp_path / "train" / "gcbc")  # seed 1000, listed first
    assert [step.command for step in prior.training] == [
        shlex.join(commands[f"train {stage}"]) for stage in ("savi", "dynamics")
    ] + [shlex.join(commands["train policy seed 2000"])]
    assert not any("--seed" in argument for argument in commands["train policy"] + commands["train gcbc"])
    assert "--seed=3000" in commands["train gcbc seed 3000"]
    assert f"--output_dir={tmp_path / 'train' / 'gcbc_seed3000'}" in commands["train gcbc seed 3000"]
    validate = commands["validate policy seed 3000"]
    assert {"--policy.planner=none", f"--env.dataset_root={tmp_path / 'data' / 'val'}"} <= set(validate)
    assert {
        "--eval.n_episodes=20",
        f"--policy.path={checkpoint_of(tmp_path / 'train' / 'policy_seed3000')}",
    } <= (set(validate))
    assert not any("planner" in argument for argument in commands["validate gcbc seed 1000"])

    note = pipeline.selection_note(job, "slot_mpc", prior)
    assert "**Seed selection of the policy prior** (`--select-seeds 1000 2000 3000`)" in note
    assert "| 1000 | 1/4 | 2.00 |  |\n| 2000 | 3/4 | 1.00 | yes |\n| 3000 | 3/4 | 0.50 |  |" in note
    assert "took 6 min" in note and shlex.join(validate) in note


def test_select_savi_seeds_trains_the_later_stages_on_the_best_decomposing_savi(monkeypatch, tmp_path):
    """SAVi is trained per seed and scored on the validation split's masks; the highest tracked FG-ARI wins
    (ties: mBO), and the later stages, with their own seed selection, train on it in its own folder."""
    scores = {1000: (0.18, 0.30), 2000: (0.75, 0.39), 3000: (0.75, 0.40)}
    commands = {}

    def fake_run(name, command, done, logs, **_):
        commands[name] = command
        if name.startswith(("score", "validate")):
            done.parent.mkdir(parents=True, exist_ok=True)
        if name.startswith("score"):
            fg_ari, mbo = scores[int(name.split()[-1])]
            done.write_text(
                json.dumps({"fg_ari_tracked": fg_ari, "mbo_tracked": mbo, "fg_ari": 0.5, "mbo": 0.25})
            )
        if name.startswith("validate"):
            metrics = {"successes": [True, False], "max_rewards": [1.0, 0.5]}
            done.write_text(json.dumps({"per_task": [{"task_group": "lever-pull-v3", "metrics": metrics}]}))
        return pipeline.Step(shlex.join(command), 60.0)

    monkeypatch.setattr(pipeline, "run", fake_run)
    seeds = ["--select-savi-seeds", "1000", "2000", "3000", "--select-seeds", "1000", "2000"]
    job, _ = parse_job(["--output", str(tmp_path), "--task", "lever-pull-v3", *seeds])
    prior = pipeline.train_model(job, "slot_mpc")

    kept = tmp_path / "train" / "savi_seed3000"
    assert prior.checkpoint == checkpoint_of(kept / "policy")  # the prior's seeds tie: the first is kept
    assert not any("--seed" in argument for argument in commands["train savi"])
    assert "--seed=3000" in commands["train savi seed 3000"]
    assert f"--output_dir={kept / 'savi'}" in commands["train savi seed 3000"]
    score = commands["score savi seed 2000"]
    assert f"--dataset-root={tmp_path / 'data' / 'val'}" in score
    assert f"--policy-path={checkpoint_of(tmp_path / 'train' / 'savi_seed2000' / 'savi')}" in score
    dynamics = commands["train savi3000 dynamics"]
    assert {f"--output_dir={kept / 'dynamics'}", f"--policy.path={checkpoint_of(kept / 'savi')}"} <= set(
        dynamics
    )
    assert f"--output_dir={kept / 'policy_seed2000'}" in commands["train savi3000 policy seed 2000"]
    validate = commands["validate savi3000 policy seed 2000"]
    assert f"--output_dir={tmp_path / 'eval' / 'val' / 'slot_mpc_savi3000_seed2000'}" in validate
    assert [step.command for step in prior.training] == [
        shlex.join(commands[name])
        for name in ("train savi seed 3000", "train savi3000 dynamics", "train savi3000 policy")
    ]

    note = pipeline.savi_selection_note(job, prior)
    assert "**Seed selection of SAVi** (`--select-savi-seeds 1000 2000 3000`)" in note
    table = "| 1000 | 0.180 | 0.300 | 0.500 | 0.250 |  |\n| 2000 | 0.750 | 0.390 | 0.500 | 0.250 |  |\n"
    assert table + "| 3000 | 0.750 | 0.400 | 0.500 | 0.250 | yes |" in note
    assert "took 6 min" in note and shlex.join(score) in note
    assert "--masks" in pipeline.build_dataset(job, "expert", "val", 20).command.split()


def test_a_savi_race_finishes_only_the_seed_that_leads_at_its_step(monkeypatch, tmp_path):
    """With --savi-race-steps, each seed trains and is scored up to that step of its run only; the leader
    there is trained on to the end (resumed in its own folder), scored again, and the later stages train on
    it, its race counted in its training time."""
    at_race = {1000: (0.10, 0.30), 2000: (0.55, 0.35), 3000: (0.09, 0.25)}
    commands, stops = {}, {}

    def fake_run(name, command, done, logs, stop_when=None, **_):
        commands[name], stops[name] = command, stop_when
        if name.startswith("score"):
            seed = int(name.split()[3])
            fg_ari, mbo = at_race[seed] if name.endswith("at step 400") else (0.75, 0.40)
            done.parent.mkdir(parents=True, exist_ok=True)
            done.write_text(
                json.dumps({"fg_ari_tracked": fg_ari, "mbo_tracked": mbo, "fg_ari": 0.5, "mbo": 0.25})
            )
        return pipeline.Step(shlex.join(command), 60.0)

    monkeypatch.setattr(pipeline, "run", fake_run)
    seeds = ["--select-savi-seeds", "1000", "2000", "3000", "--savi-race-steps", "400"]
    job, _ = parse_job(["--output", str(tmp_path), "--task", "lever-pull-v3", "--savi-steps", "2400", *seeds])
    prior = pipeline.train_model(job, "slot_mpc")

    kept = tmp_path / "train" / "savi_seed2000"
    raced = ["train savi to step 400", "train savi seed 2000 to step 400", "train savi seed 3000 to step 400"]
    assert all(stops[name] is not None for name in raced)
    assert "--steps=2400" in commands["train savi seed 3000 to step 400"]  # the whole run's schedule
    score = commands["score savi seed 3000 at step 400"]
    step400 = tmp_path / "train" / "savi_seed3000" / "savi" / "checkpoints" / "000400" / "pretrained_model"
    assert f"--policy-path={step400}" in score
    assert stops["train savi seed 2000"] is None and "train savi seed 1000" not in commands
    assert commands["train savi seed 2000"] == commands["train savi seed 2000 to step 400"]
    assert f"--policy-path={checkpoint_of(kept / 'savi')}" in commands["score savi seed 2000"]
    assert f"--policy.path={checkpoint_of(kept / 'savi')}" in commands["train savi2000 dynamics"]
    assert prior.training[0].seconds == 120.0 and prior.savi_kept.result["fg_ari_tracked"] == 0.75

    note = pipeline.savi_selection_note(job, prior)
    assert "`--select-savi-seeds 1000 2000 3000 --savi-race-steps 400`" in note
    assert "for 400 of its 2400 steps" in note and "trained on to step 2400" in note
    assert (
        "| FG-ARI tracked at step 400 |" in note and "| 2000 | 0.550 | 0.350 | 0.500 | 0.250 | yes |" in note
    )
    assert (
        "0.750 / 0.400" in note
        and "took 8 min" in note
        and shlex.join(commands["score savi seed 2000"]) in note
    )


def test_a_savi_race_needs_seeds_and_a_checkpoint_step_within_the_run(capsys):
    race = ["--savi-steps", "2400", "--savi-race-steps"]
    for argv, error in (
        ([*race, "400"], "races the seeds of --select-savi-seeds"),
        (["--select-savi-seeds", "1", "2", *race, "500"], "a multiple of 400) below its 2400 training steps"),
        (
            ["--select-savi-seeds", "1", "2", *race, "2400"],
            "a multiple of 400) below its 2400 training steps",
        ),
    ):
        with pytest.raises(SystemExit):
            parse_job(argv)
        assert error in capsys.readouterr().err


@pytest.mark.slow
def test_a_training_told_to_stop_at_a_checkpoint_stops_there(monkeypatch, capsys, tmp_path):
    """A real lerobot-train run stopped once it saved the step's checkpoint: the checkpoint is there, the run
    is not finished (a later call resumes it, as a stopped training), and calling again skips it."""
    monkeypatch.setattr(pipeline, "CHECKPOINT_EVERY", 1)
    job, _ = parse_job(["--output", str(tmp_path)])
    write_synthetic_dataset(job.data / "expert", episodes=2, length=10)
    job.logs.mkdir()
    small = ("--batch_size=2", "--num_workers=0")
    out = tmp_path / "stopped"
    step = pipeline.lerobot_train(job, "train stopped", "gcbc", 100_000, out, *small, stop_at=2)
    assert (out / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors").is_file()
    done, total = training_progress(out)
    assert 2 <= done < total == 100_000 and "--steps=100000" in step.command
    capsys.readouterr()
    pipeline.lerobot_train(job, "train stopped", "gcbc", 100_000, out, *small, stop_at=2)
    assert "[skip] train stopped" in capsys.readouterr().out


def test_select_savi_seeds_needs_a_validation_split_with_object_masks(tmp_path):
    job, _ = parse_job(["--output", str(tmp_path), "--select-savi-seeds", "1000", "2000"])
    write_synthetic_dataset(job.data / "val", episodes=1, length=2)
    with pytest.raises(SystemExit, match="has no object masks .*Delete that folder and run again"):
        pipeline.check_val_masks(job)


def test_select_seeds_needs_two_distinct_seeds(capsys):
    for flag in ("--select-seeds", "--select-savi-seeds"):
        for seeds in (["1000"], ["1000", "1000"]):
            with pytest.raises(SystemExit):
                parse_job([flag, *seeds])
            assert f"{flag}: give two or more distinct seeds" in capsys.readouterr().err


def test_an_evaluation_whose_command_changed_runs_again(tmp_path, capsys):
    done = tmp_path / "out" / "eval_info.json"
    write = [sys.executable, "-c", f"import pathlib; pathlib.Path({str(done)!r}).write_text('{{}}')"]
    done.parent.mkdir()
    run("evaluate gradient", write, done, tmp_path, redo_if_changed=True)
    run("evaluate gradient", write, done, tmp_path, redo_if_changed=True)
    assert "[skip] evaluate gradient" in capsys.readouterr().out
    other = [*write, "--policy.path=another"]
    step = run("evaluate gradient", other, done, tmp_path, redo_if_changed=True)
    assert "[redo] evaluate gradient: its command changed" in capsys.readouterr().out
    assert step.command == shlex.join(other) and done.is_file()
    run("build data", write, done, tmp_path)  # other steps keep what exists
    assert "[skip] build data" in capsys.readouterr().out

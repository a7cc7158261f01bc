"""Real `lerobot-eval` runs of tiny checkpoints on the slotmpc_* env types, and the results table on them."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION

from lerobot_slotmpc import GCBCConfig, GCBCPolicy, make_gcbc_pre_post_processors
from lerobot_slotmpc.evaluation.report import main as report

pytestmark = pytest.mark.slow


def lerobot_eval(checkpoint, env_type, task, dataset_root, output_dir, *extra):
    """Runs lerobot-eval: one episode of 4 steps in one env unless `extra` flags say otherwise."""
    command = [
        str(Path(sys.executable).with_name("lerobot-eval")),
        f"--policy.path={checkpoint}",
        "--policy.device=cpu",
        f"--env.type={env_type}",
        f"--env.task={task}",
        f"--env.dataset_root={dataset_root}",
        f"--output_dir={output_dir}",
        "--env.episode_length=4",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        *extra,
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def successes(output_dir) -> list[bool]:
    (task,) = json.loads((output_dir / "eval_info.json").read_text())["per_task"]
    return task["metrics"]["successes"]


def test_metaworld_eval_in_async_workers_writes_success_figures_videos_and_a_results_row(
    metaworld_eval, tiny_checkpoint, tmp_path, capsys
):
    output = tmp_path / "prior"
    batch = ("--eval.n_episodes=2", "--eval.batch_size=2", "--eval.use_async_envs=true")
    result = lerobot_eval(
        tiny_checkpoint(4), "slotmpc_metaworld", "button-press-v3", metaworld_eval, output, *batch
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert len(successes(output)) == 2
    info = json.loads((output / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2 and "pc_success" in info["overall"]
    assert (output / "videos" / "button-press-v3_0" / "eval_episode_0.mp4").is_file()
    report([str(output)])
    # Meta-World's dense reward: the failing episodes' mean highest reward is read back, above 0.
    row = r"\| prior \| button-press-v3 \| 0/2 \| 0\.00 \| \[0\.00, 0\.66\] \| 0\.(?!00)\d\d \| n/a \|"
    assert re.search(row, capsys.readouterr().out)


def test_dino_wm_protocol_counts_state_distance_successes(metaworld_eval, tiny_checkpoint, tmp_path):
    # One-step sub-trajectories: any small first action ends within 0.3 of the goal state.
    protocol = ("--env.protocol=dino_wm", "--env.subtrajectory_length=1", "--eval.n_episodes=2")
    output = tmp_path / "out"
    result = lerobot_eval(
        tiny_checkpoint(4), "slotmpc_metaworld", "button-press-v3", metaworld_eval, output, *protocol
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert successes(output) == [True, True]


def test_robosuite_eval_writes_a_success_figure(robosuite_eval, tiny_checkpoint, tmp_path):
    output = tmp_path / "out"
    result = lerobot_eval(tiny_checkpoint(7), "slotmpc_robosuite", "stack", robosuite_eval, output)
    assert result.returncode == 0, result.stderr[-3000:]
    assert successes(output) == [False]


def test_checkpoint_of_another_image_size_evaluates_on_frames_its_preprocessor_resizes(
    metaworld_eval, tiny_checkpoint, tmp_path
):
    checkpoint = tiny_checkpoint(4, image_size=32)  # the env renders 64x64 frames and goal images
    output = tmp_path / "out"
    result = lerobot_eval(checkpoint, "slotmpc_metaworld", "button-press-v3", metaworld_eval, output)
    assert result.returncode == 0, result.stderr[-3000:]
    assert successes(output) == [False]


def test_gcbc_checkpoint_evaluates_on_the_same_env_and_logs_its_time_per_step(metaworld_eval, tmp_path):
    config = GCBCConfig(encoder_channels=4, hidden_dim=16, device="cpu", push_to_hub=False)
    config.input_features = {"observation.image": PolicyFeature(FeatureType.VISUAL, (3, 64, 64))}
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (4,))}
    path = tmp_path / "gcbc"
    GCBCPolicy(config).save_pretrained(path)
    for processor in make_gcbc_pre_post_processors(config):
        processor.save_pretrained(path)
    output, log = tmp_path / "out", tmp_path / "out" / "planning_times.jsonl"
    result = lerobot_eval(
        path, "slotmpc_metaworld", "button-press-v3", metaworld_eval, output, f"--policy.planning_log={log}"
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert successes(output) == [False]
    assert len(log.read_text().splitlines()) == 4  # one line per select_action call of the 4-step episode

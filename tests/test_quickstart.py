"""The README's main job, end to end at the smallest sizes: data, three stages, two evaluations, the page."""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

TINY_JOB = {
    "--random-episodes": 2,
    "--expert-episodes": 2,
    "--eval-episodes": 1,
    "--episode-length": 3,
    "--savi-steps": 1,
    "--dynamics-steps": 1,
    "--policy-steps": 1,
}


def test_main_job_runs_end_to_end_and_resumes(tmp_path):
    command = [sys.executable, "-m", "lerobot_slotmpc.quickstart", "--output", str(tmp_path)]
    command += [str(v) for item in TINY_JOB.items() for v in item]
    first = subprocess.run(command, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert "| gradient | button-press-v3 | " in first.stdout and "| none | button-press-v3 | " in first.stdout
    for planner in ("gradient", "none"):
        info = json.loads((tmp_path / "eval" / planner / "eval_info.json").read_text())
        assert info["overall"]["n_episodes"] == 1
    page = (tmp_path / "docs" / "results.md").read_text()
    assert "slot-mpc (gradient)" in page and "policy prior alone" in page
    assert (tmp_path / "docs" / "slots_button-press-v3.png").is_file()

    again = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0
    assert again.stdout.count("[skip]") == 9  # 3 datasets, 3 stages, 2 evaluations and the page

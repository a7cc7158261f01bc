"""The benchmark scripts run on the profiles they are documented with (tiny step counts; no timing asserted)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("config", ["configs/cpu/button-press-v3/savi.yaml", "configs/cpu/stack/savi.yaml"])
def test_savi_step_times_a_profile_that_learns_from_object_masks(config):
    command = [sys.executable, "benchmarks/savi_step.py", "--config", config, "--variant", "profile"]
    command += ["--batch-size", "2", "--steps", "1"]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    timing = json.loads(result.stdout.strip().splitlines()[-1])
    assert timing["config"] == config and timing["profile"] > 0

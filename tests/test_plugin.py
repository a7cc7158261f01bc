"""LeRobot must find the plugin after one install, with no flag: by the distribution's name."""

import importlib.metadata
import subprocess
import sys


def test_distribution_name_matches_lerobots_plugin_prefix():
    name = importlib.metadata.distribution("lerobot_policy_slotmpc").metadata["Name"]
    assert name.startswith("lerobot_policy_"), f"LeRobot skips distributions named {name!r}"


def test_lerobot_discovers_the_policy_and_envs_by_itself():
    """In a fresh interpreter, LeRobot's own discovery (as lerobot-train and lerobot-eval run it) registers
    the `slot_mpc` and `gcbc` policies and the `slotmpc_*` env types."""
    code = (
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "from lerobot.configs.policies import PreTrainedConfig\n"
        "from lerobot.envs.configs import EnvConfig\n"
        "assert 'slot_mpc' not in PreTrainedConfig.get_known_choices()\n"
        "register_third_party_plugins()\n"
        "print(sorted(PreTrainedConfig.get_known_choices()), sorted(EnvConfig.get_known_choices()))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    for name in ("'slot_mpc'", "'gcbc'", "'slotmpc_metaworld'", "'slotmpc_robosuite'"):
        assert name in result.stdout

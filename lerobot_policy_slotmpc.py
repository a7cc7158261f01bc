"""LeRobot plugin entry point: importing it registers the slot_mpc policy and the slotmpc_* envs."""

import lerobot_slotmpc  # noqa: F401

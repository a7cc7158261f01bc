"""Simulators, scripted experts and exploration policies for Meta-World and robosuite tasks (no LeRobot code).

Importing this package defaults ``MUJOCO_GL`` to ``egl`` (headless rendering) before MuJoCo is loaded;
a value already set by the user wins.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot_slotmpc.envs.experts import make_expert
from lerobot_slotmpc.envs.exploration import make_explorer
from lerobot_slotmpc.envs.simulators import TASKS, Simulator, make_simulator

__all__ = ["TASKS", "Simulator", "make_expert", "make_explorer", "make_simulator"]

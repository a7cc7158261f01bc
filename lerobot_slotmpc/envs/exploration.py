"""Random exploration that reaches and touches the task objects.

The end effector is steered towards a sequence of targets. The first target, and later ones with probability
`_OBJECT_TARGET_PROB`, is a task object's position, shifted beyond it along the horizontal line from the end effector and
jittered, so the arm sweeps through objects: it pushes, hits and sometimes grasps them; the others are uniform points of the simulator's workspace box. A target is held for a random
number of steps. On top of the proportional motion, translation gets temporally correlated AR(1) noise;
rotation commands (robosuite) follow a mean-reverting orientation offset so the wrist turns and comes back
instead of drifting; the gripper switches between open and closed at random, mostly staying put.
"""

from collections.abc import Callable

import numpy as np

from lerobot_slotmpc.envs.simulators import Simulator

_OBJECT_TARGET_PROB = 0.7
_OBJECT_JITTER = 0.03  # metres, std of the offset added to object targets
_PUSH_THROUGH = 0.06  # object targets lie up to this far beyond the object, seen from the end effector
_HOLD_STEPS = {"metaworld": (20, 60), "robosuite": (8, 25)}  # range of steps a target is kept
# Fraction of the remaining distance requested per step (robosuite's OSC covers only part of a request).
_GAIN = {"metaworld": 0.5, "robosuite": 2.0}
_NOISE_RHO = 0.9  # AR(1) correlation of the translation noise
_NOISE_STD = 0.4  # stationary std of the translation noise, in action units
_ROT_RHO = 0.95  # per-step retention of the orientation offset
_ROT_STD = np.array([0.1, 0.1, 0.5])  # stationary std of the (roll, pitch, yaw) offset, radians
_GRIPPER_SWITCH_PROB = 0.05


def make_explorer(sim: Simulator, rng: np.random.Generator) -> Callable[[], np.ndarray]:
    """Returns a stateful random-exploration policy for `sim`; call it once per step, after `sim.reset`."""
    rot_dims = sim.action_dim - 4
    hold_low, hold_high = _HOLD_STEPS[sim.suite]
    state = {"target": None, "left": 0, "noise": np.zeros(3), "rot": np.zeros(rot_dims), "grip": -1.0}
    innovation = _NOISE_STD * np.sqrt(1 - _NOISE_RHO**2)
    rot_innovation = _ROT_STD[:rot_dims] * np.sqrt(1 - _ROT_RHO**2)

    def new_target() -> np.ndarray:
        if state["target"] is None or rng.random() < _OBJECT_TARGET_PROB:
            objects = sim.object_positions()
            target = objects[rng.integers(len(objects))]
            heading = target[:2] - sim.eef_position()[:2]
            push = rng.uniform(0.0, _PUSH_THROUGH) * heading / max(np.linalg.norm(heading), 1e-6)
            target = target + np.append(push, 0.0) + rng.normal(0.0, _OBJECT_JITTER, 3)
        else:
            target = rng.uniform(sim.workspace_low, sim.workspace_high)
        return np.clip(target, sim.workspace_low, sim.workspace_high)

    def act() -> np.ndarray:
        if state["left"] <= 0:
            state["target"], state["left"] = new_target(), rng.integers(hold_low, hold_high + 1)
        state["left"] -= 1
        state["noise"] = _NOISE_RHO * state["noise"] + innovation * rng.normal(size=3)
        move = _GAIN[sim.suite] * (state["target"] - sim.eef_position()) / sim.translation_scale
        offset = state["rot"]
        state["rot"] = _ROT_RHO * offset + rot_innovation * rng.normal(size=rot_dims)
        if rng.random() < _GRIPPER_SWITCH_PROB:
            state["grip"] = -state["grip"]
        rotation = (state["rot"] - offset) / sim.rotation_scale if rot_dims else np.zeros(0)
        action = np.concatenate([move + state["noise"], rotation, [state["grip"]]])
        return np.clip(action, sim.action_low, sim.action_high).astype(np.float32)

    return act

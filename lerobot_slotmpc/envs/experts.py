"""Scripted experts: Meta-World's own policies and pick-and-place controllers for the robosuite tasks.

The robosuite expert is a phase machine over end-effector waypoints, closed-loop on the simulator's object
poses: hover above the grasp point with the fingers aligned to the object, descend, close, lift, carry the
held object over its place target while turning it into the target's orientation, lower it, open and retreat.
Stack grasps the red cube and places it on the green one; Square grasps the nut's handle and drops the nut over
the square peg.
"""

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_slotmpc.envs.simulators import Simulator

_METAWORLD_POLICIES = {
    "button-press-v3": "SawyerButtonPressV3Policy",
    "lever-pull-v3": "SawyerLeverPullV3Policy",
}


def make_expert(sim: Simulator) -> Callable[[], np.ndarray]:
    """Returns the scripted expert for `sim`'s task; call it once per step, after `sim.reset`."""
    if sim.suite == "metaworld":
        return _metaworld_expert(sim)
    return _PickAndPlace(sim, _PLANS[sim.task])


def _metaworld_expert(sim: Simulator) -> Callable[[], np.ndarray]:
    import metaworld.policies

    policy = getattr(metaworld.policies, _METAWORLD_POLICIES[sim.task])()

    def act() -> np.ndarray:
        with warnings.catch_warnings():  # the policies warn whenever their gain saturates the action
            warnings.simplefilter("ignore")
            action = policy.get_action(sim.observation)
        return np.clip(action, sim.action_low, sim.action_high).astype(np.float32)

    return act


def _wrap(angle: float, period: float) -> float:
    """`angle` shifted by multiples of `period` into [-period / 2, period / 2)."""
    return (angle + period / 2) % period - period / 2


def _yaw(vector: np.ndarray) -> float:
    return float(np.arctan2(vector[1], vector[0]))


@dataclass(frozen=True)
class _Plan:
    """Task geometry for `_PickAndPlace`; heights are of the held body's centre above the table top (metres)."""

    grasp: Callable  # sim -> (grasp point, direction the fingers must close along)
    grasp_period: float  # the grasp looks the same after turning the gripper by this yaw (radians)
    held: str  # body carried after the grasp
    target: str  # body the held one is put on or over
    place_period: float  # the held body sits the same on the target after turning it by this yaw
    carry_height: float
    place_height: float  # the gripper opens here
    place_tolerance: float  # xy error of the held body accepted before lowering (metres)


def _stack_grasp(sim) -> tuple[np.ndarray, np.ndarray]:
    pos, rot = sim.body_pose("cubeA")
    return pos, rot[:, 0]


def _square_grasp(sim) -> tuple[np.ndarray, np.ndarray]:
    _, rot = sim.body_pose("nut")
    return sim.handle_position(), rot[:, 1]  # the handle extends along the nut's x axis: pinch across it


_PLANS = {
    "stack": _Plan(
        grasp=_stack_grasp,
        grasp_period=np.pi / 2,
        held="cubeA",
        target="cubeB",
        place_period=np.pi / 2,
        carry_height=0.12,
        place_height=0.075,
        place_tolerance=0.005,
    ),
    "square_d1": _Plan(
        grasp=_square_grasp,
        grasp_period=np.pi,
        held="nut",
        target="peg",
        place_period=np.pi / 2,
        carry_height=0.16,
        place_height=0.04,
        place_tolerance=0.003,
    ),
}

_HOVER = 0.08  # metres above the grasp point before descending
_POS_GAIN = 3.0
_ROT_GAIN = 1.0
_ALIGNED = 0.05  # radians of orientation error accepted before descending or lowering
_CLOSE_STEPS = 8
_OPEN_STEPS = 6
_STALL_STEPS = 20  # lowering stops when the held body sank less than _STALL_DROP in this many steps
_STALL_DROP = 0.002
_RETREAT = np.array([-0.1, 0.0, 0.12])  # move back and up after releasing, clearing the camera's view
_DROPPED = 0.05  # eef this far above the held body's centre means the grasp was lost


class _PickAndPlace:
    """Phase machine producing OSC_POSE actions for one robosuite pick-and-place episode.

    Phases: hover -> descend -> close -> lift -> carry -> lower -> release -> retreat (lift and carry fall
    back to hover when the grasp slips). Each phase is the method of the same name; it returns the action and
    may switch `self.phase`.
    """

    def __init__(self, sim, plan: _Plan):
        self.sim, self.plan = sim, plan
        self.table_z = sim.table_height
        self.phase, self.timer = "hover", 0
        self.home = sim.eef_rotation()
        self.home_finger_yaw = _yaw(sim.finger_axis())
        self.yaw = 0.0  # gripper yaw relative to `home`
        self.heights: list[float] = []  # held-body heights while lowering

    def __call__(self) -> np.ndarray:
        return getattr(self, f"_{self.phase}")()

    def _action(self, target: np.ndarray, grip: float) -> tuple[np.ndarray, float, float]:
        """Action towards eef position `target` at gripper yaw `self.yaw`, plus both remaining errors."""
        sim = self.sim
        pos_error = target - sim.eef_position()
        desired = Rotation.from_euler("z", self.yaw) * Rotation.from_matrix(self.home)
        rot_error = (desired * Rotation.from_matrix(sim.eef_rotation()).inv()).as_rotvec()
        action = np.concatenate(
            [
                _POS_GAIN * pos_error / sim.translation_scale,
                _ROT_GAIN * rot_error / sim.rotation_scale,
                [grip],
            ]
        )
        clipped = np.clip(action, sim.action_low, sim.action_high).astype(np.float32)
        return clipped, float(np.linalg.norm(pos_error)), float(np.linalg.norm(rot_error))

    def _held(self) -> tuple[np.ndarray, np.ndarray]:
        return self.sim.body_pose(self.plan.held)

    def _slipped(self) -> bool:
        if self.sim.eef_position()[2] - self._held()[0][2] > _DROPPED:
            self.phase = "hover"
            return True
        return False

    def _hover(self) -> np.ndarray:
        point, axis = self.plan.grasp(self.sim)
        self.yaw = _wrap(_yaw(axis) - self.home_finger_yaw, self.plan.grasp_period)
        action, pos_err, rot_err = self._action(point + (0, 0, _HOVER), -1.0)
        if pos_err < 0.01 and rot_err < _ALIGNED:
            self.phase = "descend"
        return action

    def _descend(self) -> np.ndarray:
        point, _ = self.plan.grasp(self.sim)
        action, pos_err, _ = self._action(point, -1.0)
        if pos_err < 0.005:
            self.phase, self.grasp_point, self.timer = "close", point, 0
        return action

    def _close(self) -> np.ndarray:
        self.timer += 1
        if self.timer >= _CLOSE_STEPS:
            self.phase = "lift"
        return self._action(self.grasp_point, 1.0)[0]

    def _lift(self) -> np.ndarray:
        if self._slipped():
            return self._hover()
        held, held_rot = self._held()
        height = self.table_z + self.plan.carry_height
        action, _, _ = self._action(self.sim.eef_position() + (0, 0, height - held[2]), 1.0)
        if held[2] > height - 0.01:
            turn = _yaw(self.sim.body_pose(self.plan.target)[1][:, 0]) - _yaw(held_rot[:, 0])
            self.yaw = _wrap(self.yaw + turn, self.plan.place_period)  # the smallest equivalent wrist turn
            self.phase = "carry"
        return action

    def _towards_target(self, height: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Action moving the held body over the target body at `height`; also the remaining shift, rot error."""
        held, _ = self._held()
        target = self.sim.body_pose(self.plan.target)[0]
        shift = np.append(target[:2] - held[:2], self.table_z + height - held[2])
        action, _, rot_err = self._action(self.sim.eef_position() + shift, 1.0)
        return action, shift, rot_err

    def _carry(self) -> np.ndarray:
        if self._slipped():
            return self._hover()
        action, shift, rot_err = self._towards_target(self.plan.carry_height)
        if np.linalg.norm(shift[:2]) < self.plan.place_tolerance and rot_err < _ALIGNED:
            self.phase = "lower"
        return action

    def _lower(self) -> np.ndarray:
        action, shift, _ = self._towards_target(self.plan.place_height)
        self.heights.append(self._held()[0][2])
        stalled = (
            len(self.heights) > _STALL_STEPS
            and self.heights[-_STALL_STEPS - 1] - self.heights[-1] < _STALL_DROP
        )
        if shift[2] > -0.005 or stalled:
            self.phase, self.timer = "release", 0
        return action

    def _release(self) -> np.ndarray:
        eef = self.sim.eef_position()
        self.timer += 1
        if self.timer >= _OPEN_STEPS:
            self.phase, self.retreat = "retreat", eef + _RETREAT
        return self._action(eef, -1.0)[0]

    def _retreat(self) -> np.ndarray:
        return self._action(self.retreat, -1.0)[0]

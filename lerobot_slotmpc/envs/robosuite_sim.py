"""robosuite tasks (Panda, OSC_POSE, 20 Hz) behind the `Simulator` interface.

Camera: ``agentview`` (in front of the table, looking back at the robot), rendered directly with MuJoCo's
renderer, which already returns upright frames (robosuite's own camera observations are upside down). Only
visual geoms (group 1) are drawn; sites are hidden.

Tasks:
- ``stack``: robosuite ``Stack`` with its default placement (both cubes uniform in x, y in [-0.08, 0.08] around
  the table centre, any yaw).
- ``square_d1``: robosuite ``NutAssemblySquare`` with wider initial placement in the spirit of MimicGen's D1
  variant (ranges below, in the table frame: origin at the table centre, x away from the robot). After
  robosuite's reset the square peg is moved and the square nut re-placed, both from the episode seed.

Objects of the masks: table = robosuite's ``table`` body; robot arm = the Panda from its mount
(``robot0_base``) to the wrist; gripper = the gripper's root body and fingers; stack: cube A (red),
cube B (green); square_d1: nut (the square nut), square peg (``peg1``), round peg (``peg2``). The floor and
walls (geoms of the world body) are background.

Reward: robosuite's staged (shaped) reward, so that an episode that fails still shows how far it got. stack:
reaching and grasping cube A up to 0.25, lifting it and aligning it over cube B up to 0.75, 1 once stacked;
square_d1: reaching up to 0.1, grasping the nut 0.35, lifting up to 0.5, hovering over the peg up to 0.7, and
1 more once the nut is on the peg. Success is the task's own check, never a reward threshold.

Seeding: robosuite draws placements and the robot's initial joint noise from NumPy's global generator, so
`reset` seeds it (``np.random.seed(seed)``) before resetting.
"""

import mujoco
import numpy as np
import robosuite
from robosuite.controllers import load_composite_controller_config

from lerobot_slotmpc.envs.simulators import GRIPPER, ROBOT_ARM, TABLE, Simulator, pose_names

# Square D1 placement ranges (metres / radians, table frame).
SQUARE_D1_NUT_X = (-0.2, 0.0)
SQUARE_D1_NUT_Y = (-0.2, 0.25)
SQUARE_D1_NUT_YAW = (0.0, 2 * np.pi)
SQUARE_D1_PEG_X = (0.05, 0.2)
SQUARE_D1_PEG_Y = (0.0, 0.2)
SQUARE_D1_MIN_NUT_PEG_DISTANCE = 0.15  # nut centre to either peg, in the table plane
_NUT_HALF_THICKNESS = 0.01

_TASKS = {
    "stack": ("Stack", "Stack the red cube on the green cube.", 300),
    "square_d1": ("NutAssemblySquare", "Put the square nut onto the square peg.", 400),
}


class RobosuiteSimulator(Simulator):
    """Panda arm with an OSC_POSE controller: 7-dim actions (dx, dy, dz, dax, day, daz, gripper) at 20 Hz."""

    suite = "robosuite"
    action_dim = 7
    fps = 20
    camera = "agentview"
    workspace_low = np.array([-0.25, -0.3, 0.81])
    workspace_high = np.array([0.25, 0.3, 1.05])

    def __init__(self, task: str, image_size: int = 64):
        env_name, self.description, self.max_episode_steps = _TASKS[task]
        controller = load_composite_controller_config(robot="Panda")
        arm = controller["body_parts"]["right"]
        self.translation_scale = arm["output_max"][0]
        self.rotation_scale = arm["output_max"][3]
        env = robosuite.make(
            env_name,
            robots="Panda",
            controller_configs=controller,
            has_renderer=False,
            has_offscreen_renderer=False,
            use_camera_obs=False,
            use_object_obs=False,
            control_freq=self.fps,
            hard_reset=False,
            ignore_done=True,
            reward_shaping=True,
        )
        self._env = env
        robot = env.robots[0]
        self._eef_site = robot.eef_site_id["right"]
        self._arm_qpos = np.asarray(robot._ref_joint_pos_indexes)
        self._gripper_qpos = np.asarray(robot._ref_gripper_joint_pos_indexes["right"])
        self._table_top = env.table_offset
        self.table_height = float(env.table_offset[2])
        model = env.sim.model._model
        if task == "stack":
            self._bodies = {"cubeA": env.cubeA_body_id, "cubeB": env.cubeB_body_id}
            self._movable = ("cubeA", "cubeB")
        else:
            nut = env.nuts[env.nut_id]
            self._nut_joint = nut.joints[0]
            self._bodies = {"nut": env.obj_body_id[nut.name], "peg": env.peg1_body_id}
            self._handle_site = model.site(nut.important_sites["handle"]).id
            self._other_peg_xy = model.body_pos[env.peg2_body_id][:2] - self._table_top[:2]
            self._movable = ("nut",)
        super().__init__(task, model, env.sim.data._data, image_size)

    def _object_roots(self) -> dict[str, tuple[int, ...]]:
        robot = self._env.robots[0]
        roots = {
            TABLE: "table",
            ROBOT_ARM: robot.robot_model.root_body,
            GRIPPER: robot.gripper["right"].root_body,
        }
        objects = {name: (self._model.body(body).id,) for name, body in roots.items()}
        objects |= {_OBJECT_NAMES[name]: (body,) for name, body in self._bodies.items()}
        if self.task == "square_d1":
            objects["round peg"] = (self._env.peg2_body_id,)
        return objects

    def _make_scene_option(self) -> mujoco.MjvOption:
        option = mujoco.MjvOption()
        option.geomgroup[:] = 0
        option.geomgroup[1] = 1
        option.sitegroup[:] = 0
        return option

    def reset(self, seed: int) -> np.ndarray:
        np.random.seed(seed)
        self._env.reset()
        if self.task == "square_d1":
            self._place_square_d1(np.random.default_rng(seed))
        mujoco.mj_forward(self._model, self._data)
        return self.render()

    def _place_square_d1(self, rng: np.random.Generator) -> None:
        peg_xy = rng.uniform(
            (SQUARE_D1_PEG_X[0], SQUARE_D1_PEG_Y[0]), (SQUARE_D1_PEG_X[1], SQUARE_D1_PEG_Y[1])
        )
        while True:
            nut_xy = rng.uniform(
                (SQUARE_D1_NUT_X[0], SQUARE_D1_NUT_Y[0]), (SQUARE_D1_NUT_X[1], SQUARE_D1_NUT_Y[1])
            )
            gaps = np.linalg.norm(np.stack([peg_xy, self._other_peg_xy]) - nut_xy, axis=1)
            if gaps.min() >= SQUARE_D1_MIN_NUT_PEG_DISTANCE:
                break
        yaw = rng.uniform(*SQUARE_D1_NUT_YAW)
        self._model.body_pos[self._bodies["peg"], :2] = self._table_top[:2] + peg_xy
        nut_pos = self._table_top + (*nut_xy, _NUT_HALF_THICKNESS)  # resting on the table
        nut_quat = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        self._env.sim.data.set_joint_qpos(self._nut_joint, np.concatenate([nut_pos, nut_quat]))

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict]:
        _, reward, _, info = self._env.step(np.asarray(action, dtype=np.float64))
        return self.render(), float(reward), bool(self._env._check_success()), info

    def system_state(self) -> np.ndarray:
        """Arm joints (7), eef position (3) and quaternion (4, wxyz), finger joints (2), then per object its
        position and quaternion (Stack: cubeA, cubeB; Square: nut) and, for Square, the peg position (3)."""
        data = self._data
        eef_quat = np.empty(4)
        mujoco.mju_mat2Quat(eef_quat, data.site_xmat[self._eef_site])
        parts = [data.qpos[self._arm_qpos], self.eef_position(), eef_quat, data.qpos[self._gripper_qpos]]
        for name in self._movable:
            parts += [data.xpos[self._bodies[name]], data.xquat[self._bodies[name]]]
        if "peg" in self._bodies:
            parts.append(data.xpos[self._bodies["peg"]])
        return np.concatenate(parts).astype(np.float32)

    @property
    def state_names(self) -> tuple[str, ...]:
        arm = tuple(f"arm_joint{i}" for i in range(len(self._arm_qpos)))
        fingers = tuple(f"finger_joint{i}" for i in range(len(self._gripper_qpos)))
        names = arm + pose_names("eef") + fingers
        names += sum((pose_names(name) for name in self._movable), ())
        return names + (pose_names("peg", quaternion=False) if "peg" in self._bodies else ())

    def eef_position(self) -> np.ndarray:
        return self._data.site_xpos[self._eef_site].copy()

    def eef_rotation(self) -> np.ndarray:
        """(3, 3) end-effector orientation in the world frame."""
        return self._data.site_xmat[self._eef_site].reshape(3, 3).copy()

    def object_positions(self) -> np.ndarray:
        """Stack: both cubes; Square: the nut's handle (its centre is a hole the fingers pass through)."""
        if self.task == "square_d1":
            return self.handle_position()[None]
        return np.stack([self._data.xpos[self._bodies[name]] for name in self._movable])

    def body_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and (3, 3) orientation of a task body: cubeA/cubeB (stack) or nut/peg (square_d1)."""
        body = self._bodies[name]
        return self._data.xpos[body].copy(), self._data.xmat[body].reshape(3, 3).copy()

    def handle_position(self) -> np.ndarray:
        """World position of the square nut's handle (square_d1 only)."""
        return self._data.site_xpos[self._handle_site].copy()

    def finger_axis(self) -> np.ndarray:
        """Unit vector (world frame) along which the fingers close."""
        left, right = (self._data.xpos[self._model.body(name).id] for name in _FINGER_BODIES)
        axis = left - right
        return axis / np.linalg.norm(axis)

    def close(self) -> None:
        super().close()
        self._env.close()


_OBJECT_NAMES = {"cubeA": "cube A", "cubeB": "cube B", "nut": "nut", "peg": "square peg"}
_FINGER_BODIES = ("gripper0_right_leftfinger", "gripper0_right_rightfinger")

"""Meta-World v3 tasks behind the `Simulator` interface.

Camera: ``corner2`` moved to ``(0.75, 0.075, 0.7)``, the placement LeRobot's Meta-World environment uses. That
camera is mounted upside down, so frames are rotated by 180 degrees (both axes flipped, as LeRobot does), which
makes them upright. Object placement comes from the task's own random reset space, drawn from the episode seed
(``seeded_rand_vec``), so a seed always gives the same scene.

Objects of the masks (root bodies of Meta-World's models): table = ``tablelink`` and its rim
``RetainingWall``; robot arm = the Sawyer from its pedestal (``base``) to the wrist; gripper = ``right_hand`` (the
gripper base and the fingers); button-press: button box = ``box``, button = ``button``; lever-pull: lever base =
``lever`` (the housing), lever = ``lever_link1`` (the arm and its knob). The floor and walls (geoms of the
world body), the sky and the lever's goal site are background.
"""

import mujoco
import numpy as np
from metaworld import MT1

from lerobot_slotmpc.envs.simulators import GRIPPER, ROBOT_ARM, TABLE, Simulator, pose_names

_CAMERA_POS = (0.75, 0.075, 0.7)
_DESCRIPTIONS = {
    "button-press-v3": "Press the button.",
    "lever-pull-v3": "Pull the lever up.",
}
# Object name -> root bodies, per task (after the table, robot arm and gripper every task has).
_COMMON_OBJECTS = {TABLE: ("tablelink", "RetainingWall"), ROBOT_ARM: ("base",), GRIPPER: ("right_hand",)}
_TASK_OBJECTS = {
    "button-press-v3": {"button box": ("box",), "button": ("button",)},
    "lever-pull-v3": {"lever base": ("lever",), "lever": ("lever_link1",)},
}
# Meta-World's current 18 observation values: hand xyz, gripper opening, object 1 pos+quat, object 2 pos+quat
# (these tasks have one object; the second's values are zero).
_OBJECT_POS = slice(4, 7)
_STATE_OBJECT = {"button-press-v3": "button", "lever-pull-v3": "lever"}


class MetaWorldSimulator(Simulator):
    """Sawyer arm with mocap end-effector control; 4-dim actions (dx, dy, dz, gripper) at 80 Hz."""

    suite = "metaworld"
    action_dim = 4
    camera = "corner2"
    workspace_low = np.array([-0.3, 0.4, 0.05])
    workspace_high = np.array([0.3, 0.9, 0.3])

    def __init__(self, task: str, image_size: int = 64):
        benchmark = MT1(task, seed=0)
        env = benchmark.train_classes[task]()
        env.set_task(benchmark.train_tasks[0])
        env._freeze_rand_vec = False  # draw object positions per reset ...
        env.seeded_rand_vec = True  # ... from the env's seeded generator
        self._env = env
        self.description = _DESCRIPTIONS[task]
        self.fps = round(1.0 / env.dt)
        self.max_episode_steps = env.max_path_length
        self.translation_scale = env.action_scale
        env.model.cam_pos[env.model.camera(self.camera).id] = _CAMERA_POS
        super().__init__(task, env.model, env.data, image_size)
        self.observation = np.zeros(39)  # Meta-World's observation vector, read by the scripted experts

    def _object_roots(self) -> dict[str, tuple[int, ...]]:
        objects = _COMMON_OBJECTS | _TASK_OBJECTS[self.task]
        return {name: tuple(self._model.body(body).id for body in bodies) for name, bodies in objects.items()}

    def _orient(self, image: np.ndarray) -> np.ndarray:
        return image[::-1, ::-1]

    def reset(self, seed: int) -> np.ndarray:
        self._env.seed(seed)
        self.observation, _ = self._env.reset()
        mujoco.mj_forward(self._model, self._data)
        return self.render()

    def restore(self, seed: int, state: np.ndarray) -> np.ndarray:
        frame = super().restore(seed, state)
        self.observation = self._env._get_obs()  # the experts read the restored state from here
        return frame

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict]:
        self.observation, reward, _, _, info = self._env.step(np.asarray(action, dtype=np.float32))
        return self.render(), float(reward), bool(info["success"]), info

    def system_state(self) -> np.ndarray:
        """Hand position, gripper opening and object poses (Meta-World's 18 current observation values)."""
        return self._env._get_curr_obs_combined_no_goal().astype(np.float32)

    @property
    def state_names(self) -> tuple[str, ...]:
        hand = (*pose_names("hand", quaternion=False), "gripper_opening")
        return hand + pose_names(_STATE_OBJECT[self.task]) + pose_names("object2")

    def eef_position(self) -> np.ndarray:
        return self._env.tcp_center.copy()

    def object_positions(self) -> np.ndarray:
        return self._env._get_curr_obs_combined_no_goal()[None, _OBJECT_POS]

    def close(self) -> None:
        super().close()
        self._env.close()

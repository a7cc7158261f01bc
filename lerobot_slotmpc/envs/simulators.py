"""Suite-independent simulator interface, the task registry and `make_simulator`.

A `Simulator` wraps one MuJoCo task behind a small, deterministic interface shared by the dataset builders
and the evaluation environments. It knows nothing about LeRobot.

Actions are laid out as ``[dx, dy, dz, rotation..., gripper]`` in ``[-1, 1]``: three end-effector translation
deltas, ``action_dim - 4`` rotation deltas (robosuite only) and a gripper command (+1 closes, -1 opens).

Frames are ``uint8`` arrays of shape ``(image_size, image_size, 3)`` from one fixed camera per suite, rendered
with MuJoCo's own offscreen renderer (shadows, multisampling and reflections off) and oriented *upright*:
the world's up direction points to the top of the image. See each suite's class for its camera.

`object_ids()` renders, from the same camera, size and orientation, which object each pixel shows: a
``uint8`` map whose ids name `object_names` (0 is the background, then the table, the robot arm, the gripper
and the task's objects). Each object is the subtree of bodies below its root bodies (`_object_roots`), less
the subtrees of other objects' roots; geoms outside every object, and pixels showing no geom, are background.
"""

import abc

import mujoco
import numpy as np

TASKS: dict[str, tuple[str, ...]] = {
    "metaworld": ("button-press-v3", "lever-pull-v3"),
    "robosuite": ("stack", "square_d1"),
}

BACKGROUND, TABLE, ROBOT_ARM, GRIPPER = "background", "table", "robot arm", "gripper"
# `mj_getState` components that restore a recorded episode start (positions, velocities, mocap, warm start).
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class Simulator(abc.ABC):
    """One task of one suite: seeded resets, stepping, offscreen frames and state access."""

    suite: str
    task: str
    description: str  # human-readable task description (the dataset's task string)
    action_dim: int
    fps: int  # control rate in Hz
    camera: str
    max_episode_steps: int
    # Box the exploration policy draws end-effector targets from (world frame, metres).
    workspace_low: np.ndarray
    workspace_high: np.ndarray
    # Metres of end-effector motion requested by a translation action of 1, radians by a rotation action of 1.
    translation_scale: float
    rotation_scale: float = 0.0

    def __init__(self, task: str, model: mujoco.MjModel, data: mujoco.MjData, image_size: int):
        self.task = task
        self.action_low = -np.ones(self.action_dim, dtype=np.float32)
        self.action_high = np.ones(self.action_dim, dtype=np.float32)
        self._model, self._data = model, data
        model.vis.quality.shadowsize = 0
        model.vis.quality.offsamples = 0
        self._renderer = mujoco.Renderer(model, image_size, image_size)
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._scene_option = self._make_scene_option()
        roots = self._object_roots()
        self.object_names = (BACKGROUND, *roots)
        self.geom_objects = _geom_objects(model, roots)  # object id (index into object_names) of each geom

    @abc.abstractmethod
    def reset(self, seed: int) -> np.ndarray:
        """Starts the episode determined by `seed` and returns its first frame."""

    @abc.abstractmethod
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict]:
        """Applies one action; returns (frame, reward, success, info)."""

    @abc.abstractmethod
    def system_state(self) -> np.ndarray:
        """Low-dimensional state (robot and objects), float32, for state-distance success tests."""

    @property
    @abc.abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """The name of each value of `system_state`, e.g. ``hand_x``."""

    @abc.abstractmethod
    def eef_position(self) -> np.ndarray:
        """End-effector position (world frame, metres)."""

    @abc.abstractmethod
    def object_positions(self) -> np.ndarray:
        """(n_objects, 3) positions of the task objects the robot should interact with."""

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model being simulated (changing it changes the simulation)."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data of the current state."""
        return self._data

    @abc.abstractmethod
    def _object_roots(self) -> dict[str, tuple[int, ...]]:
        """Object name -> ids of the bodies whose subtrees form it: table, robot arm, gripper, task objects."""

    def _make_scene_option(self) -> mujoco.MjvOption:
        return mujoco.MjvOption()

    def _orient(self, image: np.ndarray) -> np.ndarray:
        """Turns the camera's raw image upright (identity unless the camera is mounted rotated)."""
        return image

    def render(self) -> np.ndarray:
        self._renderer.update_scene(self._data, camera=self.camera, scene_option=self._scene_option)
        return np.ascontiguousarray(self._orient(self._renderer.render()))

    def object_ids(self) -> np.ndarray:
        """Per-pixel object ids (S, S) uint8 of the current state, aligned with `render()`'s frame."""
        self._renderer.update_scene(self._data, camera=self.camera, scene_option=self._scene_option)
        self._renderer.enable_segmentation_rendering()
        try:
            segmentation = self._renderer.render()  # (S, S, 2): geom id and object type, -1 where none
        finally:
            self._renderer.disable_segmentation_rendering()
        geom, kind = segmentation[..., 0], segmentation[..., 1]
        ids = np.where(kind == mujoco.mjtObj.mjOBJ_GEOM, self.geom_objects[geom], 0)
        return np.ascontiguousarray(self._orient(ids.astype(np.uint8)))

    def get_state(self) -> np.ndarray:
        """Flattened MuJoCo integration state (qpos, qvel, act, mocap, ...) of the current time step."""
        state = np.empty(mujoco.mj_stateSize(self._model, _STATE_SPEC))
        mujoco.mj_getState(self._model, self._data, state, _STATE_SPEC)
        return state

    def restore(self, seed: int, state: np.ndarray) -> np.ndarray:
        """Resets to episode `seed` (which also sets per-episode model parameters), loads `state`, returns its frame."""
        self.reset(seed)
        mujoco.mj_setState(self._model, self._data, np.asarray(state, dtype=np.float64), _STATE_SPEC)
        mujoco.mj_forward(self._model, self._data)
        return self.render()

    def close(self) -> None:
        self._renderer.close()


def pose_names(name: str, position: bool = True, quaternion: bool = True) -> tuple[str, ...]:
    """`name`'s position (``name_x`` ...) and quaternion (``name_q0`` ... in the simulator's own order)."""
    return tuple(f"{name}_{axis}" for axis in "xyz" if position) + tuple(
        f"{name}_q{i}" for i in range(4) if quaternion
    )


def _geom_objects(model: mujoco.MjModel, roots: dict[str, tuple[int, ...]]) -> np.ndarray:
    """Object id of every geom (0: background) from each object's root bodies; the nearest root up the tree wins."""
    owner = {body: index for index, bodies in enumerate(roots.values(), start=1) for body in bodies}
    objects = np.zeros(model.ngeom, dtype=np.uint8)
    for geom in range(model.ngeom):
        body = model.geom_bodyid[geom]
        while body != 0 and body not in owner:
            body = model.body_parentid[body]
        objects[geom] = owner.get(body, 0)
    return objects


def make_simulator(suite: str, task: str, image_size: int = 64) -> Simulator:
    """Builds the simulator of `task` in `suite`; raises ValueError naming the valid choices otherwise."""
    if suite not in TASKS:
        raise ValueError(f"unknown suite {suite!r}; choose one of {sorted(TASKS)}")
    if task not in TASKS[suite]:
        raise ValueError(f"unknown {suite} task {task!r}; choose one of {list(TASKS[suite])}")
    if image_size <= 0:
        raise ValueError(f"image_size must be positive, got {image_size}")
    if suite == "metaworld":
        from lerobot_slotmpc.envs.metaworld_sim import MetaWorldSimulator

        return MetaWorldSimulator(task, image_size)
    from lerobot_slotmpc.envs.robosuite_sim import RobosuiteSimulator

    return RobosuiteSimulator(task, image_size)

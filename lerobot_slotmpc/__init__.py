"""Slot-MPC: goal-conditioned model predictive control over object-centric slots, as a LeRobot policy.

Importing this package registers the `slot_mpc` policy type, the `gcbc` baseline policy type and the
`slotmpc_metaworld` / `slotmpc_robosuite` env types with LeRobot, and makes LeRobot's dataset reader read
a multi-frame training sample's rows once (`dataset_reading`: the same items, read several times faster).
"""

from . import dataset_reading
from .configuration_gcbc import GCBCConfig
from .configuration_slot_mpc import SlotMPCConfig
from .envs import lerobot_envs  # registers the slotmpc_metaworld / slotmpc_robosuite env types
from .modeling_gcbc import GCBCPolicy
from .modeling_slot_mpc import SlotMPCPolicy
from .processor_gcbc import make_gcbc_pre_post_processors
from .processor_slot_mpc import make_slot_mpc_pre_post_processors

dataset_reading.install()

__all__ = [
    "GCBCConfig",
    "GCBCPolicy",
    "SlotMPCConfig",
    "SlotMPCPolicy",
    "make_gcbc_pre_post_processors",
    "make_slot_mpc_pre_post_processors",
]

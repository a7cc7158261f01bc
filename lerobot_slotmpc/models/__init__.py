"""Pure `torch.nn` models of Slot-MPC: tensors in, tensors out, no I/O."""

from .autoencoder import HolisticAutoencoder
from .blocks import KeyValueCache, SceneDecoding, SceneModel
from .goal_policy import GoalConditionedPolicy
from .policy_net import SlotPolicy
from .predictor import ActionConditionedPredictor, KVCache
from .savi import SAVi, SlotAttention

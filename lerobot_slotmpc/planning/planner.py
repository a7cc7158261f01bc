"""The planner used by `select_action`: proposes an action sequence and optimises it toward the goal slots."""

from torch import Tensor

from ..configuration_slot_mpc import SlotMPCConfig
from ..models import ActionConditionedPredictor, SceneModel, SlotPolicy


class Planner:
    """Holds the planning settings and the state carried between steps of an episode (warm starts).

    It references the policy's modules; it owns no parameters.
    """

    def __init__(
        self,
        config: SlotMPCConfig,
        *,
        scene: SceneModel,
        dynamics: ActionConditionedPredictor,
        prior: SlotPolicy,
    ):
        self.config, self.scene, self.dynamics, self.prior = config, scene, dynamics, prior

    @property
    def uses_prior(self) -> bool:
        return self.config.planner == "none" or self.config.plan_init == "policy"

    def reset(self) -> None:
        """Forget the warm start of the previous episode."""

    def clip(self, actions: Tensor) -> Tensor:
        return actions.clamp(self.config.action_low, self.config.action_high)

    def plan(self, slots: Tensor, goal_slots: Tensor) -> Tensor:
        """Plan from the current slots (B, N, D) toward the goal slots (B, N, D): actions (B, H, A)."""
        if self.config.planner == "none":
            return self.clip(self.prior(slots))[:, None]
        raise NotImplementedError(f"planner '{self.config.planner}'")

"""The planner used by `select_action`: proposes an action sequence and optimises it toward the goal slots."""

import copy
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial

import torch
from lerobot.utils.constants import ACTION
from torch import Tensor

from ..configuration_slot_mpc import SlotMPCConfig
from ..models import ActionConditionedPredictor, SceneModel, SlotPolicy
from .gradient import InitialPlan, gradient_mpc, initial_plan
from .mppi import EliteRule, mppi, shift
from .objectives import goal_cost
from .passes import PlanningPasses, planning_passes


@contextmanager
def recording_autograd() -> Iterator[None]:
    """Grad mode outside inference mode (lerobot-eval plans under it); differentiate copies of its inputs."""
    with torch.inference_mode(False), torch.enable_grad():
        yield


class Planner:
    """Holds the planning settings, the passes planning runs (`PlanningPasses`, with their rollout buffers)
    and the state carried between steps of an episode (MPPI's warm start).

    It references the policy's modules and owns no parameters; with `config.planning_dtype` other than
    float32 it rolls out copies of the dynamics and prior in that dtype, which take the policy's weights at
    each `reset()` (so they follow the weights loaded before an episode). Each of the B problems of a batch
    is planned independently of the others.
    """

    def __init__(
        self,
        config: SlotMPCConfig,
        *,
        scene: SceneModel,
        dynamics: ActionConditionedPredictor,
        prior: SlotPolicy,
    ):
        self.config, self.scene, self._models = config, scene, (dynamics, prior)
        self._planning_models: tuple[ActionConditionedPredictor, SlotPolicy] | None = None
        self._passes: PlanningPasses | None = None
        self.reset()

    @property
    def uses_prior(self) -> bool:
        return self.config.planner == "none" or self.config.plan_init == "policy"

    def reset(self) -> None:
        """Forget the previous episode's warm start; planning-dtype copies take the policy's weights anew."""
        self._prev_mean: Tensor | None = None  # MPPI's last mean (B, H, A)
        if self._planning_models not in (None, self._models):
            with torch.inference_mode(False), torch.no_grad():
                for planning, module in zip(self._planning_models, self._models, strict=True):
                    planning.load_state_dict(module.state_dict())

    def _planning_copies(self) -> tuple[ActionConditionedPredictor, SlotPolicy]:
        """The modules planning rolls out: the policy's own, or copies in `planning_dtype` made at the first
        plan and given the policy's weights again at each `reset()`. Kept across episodes, with the passes
        built on them, so that compiled passes compile once."""
        dtype = getattr(torch, self.config.planning_dtype)
        if self._planning_models is None and dtype == torch.float32:
            self._planning_models = self._models
        elif self._planning_models is None:
            # Copied outside inference mode: gradient MPC differentiates through these weights' uses.
            with torch.inference_mode(False):
                self._planning_models = tuple(copy.deepcopy(m).to(dtype) for m in self._models)
        return self._planning_models

    @property
    def passes(self) -> PlanningPasses:
        """The rollouts planning is made of, on the planning modules (compiled with `compile_planner`)."""
        if self._passes is None:
            dynamics, prior = self._planning_copies()
            source = partial(self._initial_action, prior)
            self._passes = planning_passes(dynamics, source, self.clip, compile=self.config.compile_planner)
        return self._passes

    @property
    def dynamics(self) -> ActionConditionedPredictor:
        return self._planning_copies()[0]

    @property
    def prior(self) -> SlotPolicy:
        return self._planning_copies()[1]

    def clip(self, actions: Tensor) -> Tensor:
        return actions.clamp(self.config.action_low, self.config.action_high)

    @property
    def action_dim(self) -> int:
        return self.config.output_features[ACTION].shape[0]

    @property
    def horizon(self) -> int:
        """The number of actions `plan` returns."""
        return {"gradient": self.config.gradient_horizon, "mppi": self.config.mppi_horizon, "none": 1}[
            self.config.planner
        ]

    def goal_cost(self, goal_slots: Tensor) -> Callable[[Tensor], Tensor]:
        """The configured objective toward goal slots (B, N, D): predicted slots (B, S, N, D) -> (B, S)."""
        config = self.config
        whitening = None
        if config.cost_metric == "whitened":
            whitening = self.dynamics.change_metric.whitening(config.slot_whitening_eps).to(goal_slots)
        return goal_cost(config.objective, self.scene, goal_slots, config.cost_reduction, whitening)

    def initial_action(self, slots: Tensor, goal_slots: Tensor) -> Tensor:
        """The initial plan's action (B, A) for slots and goal slots (B, N, D): the policy prior's (which
        reads the goal when goal-conditioned), or zeros."""
        return self._initial_action(self.prior, slots, goal_slots)

    def _initial_action(self, prior: SlotPolicy, slots: Tensor, goal_slots: Tensor) -> Tensor:
        if self.config.plan_init == "policy":
            return self.clip(prior(slots, goal_slots))
        return slots.new_zeros(slots.shape[0], self.action_dim)

    @torch.no_grad()
    def plan(self, slots: Tensor, goal_slots: Tensor) -> Tensor:
        """Plan from the current slots (B, N, D) toward the goal slots (B, N, D): actions (B, H, A)."""
        if self.config.planner == "none":
            return self.clip(self.prior(slots, goal_slots))[:, None]
        if self.config.planner == "gradient":
            return self._plan_gradient(slots, goal_slots)
        return self._plan_mppi(slots, goal_slots)

    @torch.no_grad()
    def imagine(self, slots: Tensor, actions: Tensor) -> Tensor:
        """The slots the dynamics expects after the plan's first action, (B, N, 1, D): time on dim 2, as
        lerobot-eval concatenates `last_predicted_latents`."""
        return self.dynamics.step(slots, actions[:, 0])[0][:, :, None]

    def initial_plan(self, slots: Tensor, goal_slots: Tensor) -> InitialPlan:
        """The initial plan rolled out over the planner's horizon (gradient MPC's starting point, the prior's
        plan for MPPI), with its cost toward the goal slots and the cost's gradient."""
        with recording_autograd():
            cost = self.goal_cost(goal_slots.clone())
            return initial_plan(
                self.passes, cost, slots.clone(), goal_slots.clone(), self.horizon, self.action_dim
            )

    def _plan_gradient(self, slots: Tensor, goal_slots: Tensor) -> Tensor:
        config = self.config
        with recording_autograd():
            slots, goal_slots = slots.clone(), goal_slots.clone()
            actions = gradient_mpc(
                self.passes,
                self.goal_cost(goal_slots),
                slots,
                goal_slots,
                horizon=config.gradient_horizon,
                action_dim=self.action_dim,
                iterations=config.gradient_iterations,
                step_size=config.gradient_step_size,
                optimizer=config.gradient_optimizer,
                clip=self.clip,
            )
        return actions

    def _plan_mppi(self, slots: Tensor, goal_slots: Tensor) -> Tensor:
        config, batch = self.config, slots.shape[0]
        cost = self.goal_cost(goal_slots)

        def plan_cost(plans: Tensor) -> Tensor:  # (B, S, H, A) -> (B, S)
            samples = plans.shape[1]
            seeds = slots.repeat_interleave(samples, dim=0)
            last = self.passes.last_slots(seeds, plans.flatten(0, 1))
            return cost(last.unflatten(0, (batch, samples)))

        fixed = self._prior_plans(slots, goal_slots, cost) if config.plan_init == "policy" else None
        num_samples = config.mppi_samples - (0 if fixed is None else config.mppi_policy_samples)
        if self._prev_mean is None:
            mean = slots.new_zeros(batch, config.mppi_horizon, self.action_dim)
        else:
            mean = shift(self._prev_mean)
        noise = torch.randn(batch, config.mppi_iterations, num_samples, *mean.shape[1:], device=slots.device)
        race = torch.empty(batch, config.mppi_elites, device=slots.device).exponential_()
        rule = EliteRule(
            config.mppi_elites,
            config.mppi_temperature,
            config.mppi_min_std,
            config.mppi_max_std,
            config.mppi_weighting,
        )
        std = torch.full_like(mean, config.mppi_max_std)  # never warm-started: a wide search every step
        actions, self._prev_mean = mppi(
            plan_cost, mean, std, noise, race, rule=rule, fixed=fixed, clip=self.clip
        )
        return actions

    def _prior_plans(
        self, slots: Tensor, goal_slots: Tensor, cost: Callable[[Tensor], Tensor]
    ) -> tuple[Tensor, Tensor]:
        """MPPI's policy-prior samples: plans (B, P, H, A) and costs (B, P), fixed across iterations.

        Each of the P samples rolls the prior out with its own Gaussian action noise of std `mppi_min_std`
        (the prior is deterministic; identical copies would crowd the elites with one plan).
        """
        config, (batch, copies) = self.config, (slots.shape[0], self.config.mppi_policy_samples)
        noise = torch.randn(batch * copies, config.mppi_horizon, self.action_dim, device=slots.device)
        repeated, goals = (s.repeat_interleave(copies, dim=0) for s in (slots, goal_slots))
        plans, last = self.passes.noisy_prior(repeated, goals, config.mppi_min_std * noise)
        plans = plans.unflatten(0, (batch, copies))
        return plans, cost(last.unflatten(0, (batch, copies)))

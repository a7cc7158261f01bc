"""The Slot-MPC LeRobot policy: staged training of SAVi, cOCVP and the policy prior; planning in select_action."""

import logging
from pathlib import Path

import torch
from huggingface_hub import ModelCard
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION
from torch import Tensor, nn

from .checkpoint_weights import load_checkpoint
from .configuration_slot_mpc import STAGES, SlotMPCConfig
from .goal_image import GoalPicture, observed_images, timed_first_action
from .models import ActionConditionedPredictor, HolisticAutoencoder, SAVi, SceneModel, SlotPolicy
from .models.mask_supervision import group_object_ids, matched_mask_loss
from .models.slot_metric import SlotStandardization, SlotWhitening
from .planning import Planner, decode_predicted_latents

# Appended to the model card LeRobot writes when a checkpoint is pushed to the Hub.
MODEL_CARD_NOTE = """
## Loading this Slot-MPC checkpoint

This policy type comes from the `lerobot_policy_slotmpc` plugin: install it next to LeRobot
(`pip install lerobot_policy_slotmpc`) and LeRobot finds it by itself, e.g.
`lerobot-eval --policy.path=<this repo> --env.type=slotmpc_metaworld --env.task=button-press-v3`.
Stages trained in these weights are recorded in the `trained_stages` buffer (savi, dynamics, policy).
"""

# What each stage needs trained before it can start, and what planning needs.
PREREQUISITES = {"savi": (), "dynamics": ("savi",), "policy": ("savi", "dynamics")}
# The action size of the (untrained) dynamics and prior when stage savi learns from a dataset without actions;
# a later stage on data with actions starts them afresh at that data's size.
NO_ACTION_DIM = 1


def action_dim_of(config: SlotMPCConfig) -> int:
    """The size of the actions the dynamics and prior act on; only stage savi may do without actions."""
    action = config.output_features.get(ACTION)
    if action is not None:
        return action.shape[0]
    if config.stage == "savi":
        return NO_ACTION_DIM
    raise ValueError(
        f"Stage '{config.stage}' learns from actions, but the dataset has no '{ACTION}' feature. Train it on a "
        "dataset with actions (e.g. one built by `python -m dataset_builders`); only stage savi learns from "
        "frames alone."
    )


def build_scene_model(config: SlotMPCConfig) -> SceneModel:
    if config.scene_model == "autoencoder":
        return HolisticAutoencoder(
            latent_dim=config.autoencoder_latent_dim,
            image_size=config.image_size,
            channels=config.encoder_channels,
        )
    return SAVi(
        num_slots=config.num_slots,
        slot_dim=config.slot_dim,
        image_size=config.image_size,
        encoder_channels=config.encoder_channels,
        encoder_layers=config.encoder_layers,
        encoder_downsample=config.encoder_downsample,
        decoder_channels=config.decoder_channels,
        decoder_broadcast_size=config.decoder_broadcast_size,
        decoder_resolution=config.decoder_resolution,
        decoder_conv_layers=config.decoder_conv_layers,
        slot_mlp_dim=config.slot_mlp_dim,
        transition_heads=config.transition_heads,
        transition_mlp_dim=config.transition_mlp_dim,
        first_iterations=config.first_frame_iterations,
        iterations=config.iterations,
        slot_init=config.slot_init,
        transition_norm=config.transition_norm,
    )


# Model keyword argument -> config field suffix, for the `predictor_*` and `policy_*` transformer sizes.
TRANSFORMER_FIELDS = {
    "token_dim": "token_dim",
    "num_layers": "layers",
    "num_heads": "heads",
    "head_dim": "head_dim",
    "mlp_dim": "mlp_dim",
}


def transformer_sizes(config: SlotMPCConfig, prefix: str) -> dict[str, int]:
    return {arg: getattr(config, f"{prefix}_{field}") for arg, field in TRANSFORMER_FIELDS.items()}


def prior_input_normalization(config: SlotMPCConfig, scene: SceneModel) -> nn.Module | None:
    """The module that normalises the prior's input slots, as `config.policy_input_normalization` says."""
    eps = config.slot_whitening_eps
    return {
        "none": lambda: None,
        "whitened": lambda: SlotWhitening(scene.slot_dim, eps),
        "per_slot": lambda: SlotStandardization(scene.num_slots, scene.slot_dim, eps),
    }[config.policy_input_normalization]()


def track_episode(scene: SceneModel, frames: Tensor, config: SlotMPCConfig) -> Tensor:
    """Slots (B, T, N, D) of episodes' frames (B, T, 3, S, S) tracked as `select_action` tracks them: with
    config.slot_tracking_window 0, the first frame parsed 1 + config.slot_burn_in times, then each frame from
    the previous slots; with a window of k, each step tracked over its last k frames."""
    window, burn_in = config.slot_tracking_window, config.slot_burn_in
    if window:
        steps = torch.arange(frames.shape[1], device=frames.device)
        last_frames = (steps[:, None] + torch.arange(1 - window, 1, device=frames.device)).clamp(min=0)
        per_step = [scene.encode_video(frames[:, index])[:, -1] for index in last_frames]
        return torch.stack(per_step, dim=1)
    first = scene.track_still(frames[:, 0], 1 + burn_in)
    if frames.shape[1] == 1:
        return first[:, None]
    return torch.cat([first[:, None], scene.encode_video(frames[:, 1:], first)], dim=1)


def parse_goal(scene: SceneModel, goal: Tensor, slots: Tensor, tracking_steps: int) -> Tensor:
    """Goal slots (B, N, D) of goal images (B, 3, S, S): parsed on their own (`tracking_steps` 0), or tracked
    from the current `slots` (B, N, D) over `tracking_steps` copies of the goal image."""
    if not tracking_steps:
        return scene.encode_frame(goal)
    return scene.track_still(goal, tracking_steps, slots)


def masked_mse(prediction: Tensor, target: Tensor, valid: Tensor) -> Tensor:
    """Mean squared error over the (B, T) entries where `valid` is True, each averaged over its own dims."""
    per_step = (prediction - target).pow(2).flatten(2).mean(-1)
    return (per_step * valid).sum() / valid.sum().clamp(min=1)


class SlotMPCPolicy(PreTrainedPolicy):
    """Goal-conditioned MPC over object-centric slots.

    `forward` trains the module selected by `config.stage` (the others frozen); `select_action` tracks the
    scene's slots through the episode, encodes the goal image once, and plans with `config.planner`.
    """

    config_class = SlotMPCConfig
    name = "slot_mpc"

    def __init__(self, config: SlotMPCConfig, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.goal_picture = GoalPicture(config)  # --policy.goal_image, read now
        self.scene = build_scene_model(config)
        io = {"slot_dim": self.scene.slot_dim, "action_dim": action_dim_of(config)}
        self.dynamics = ActionConditionedPredictor(
            **io, **transformer_sizes(config, "predictor"), zero_init_head=config.predictor_zero_init_head
        )
        normalization = prior_input_normalization(config, self.scene)
        self.prior = SlotPolicy(
            **io,
            **transformer_sizes(config, "policy"),
            input_normalization=normalization,
            goal_conditioned=config.policy_goal_conditioned,
        )
        # One flag per stage, saved with the weights: which modules have been trained so far.
        self.register_buffer("trained_stages", torch.zeros(len(STAGES), dtype=torch.bool))
        for module in self._modules_of_other_stages():
            module.requires_grad_(False)
        self.planner = Planner(config, scene=self.scene, dynamics=self.dynamics, prior=self.prior)
        self._prerequisites_checked = False
        self.reset()

    # --- Training -------------------------------------------------------------------------------------------
    def _stage_module(self, stage: str) -> nn.Module:
        return {"savi": self.scene, "dynamics": self.dynamics, "policy": self.prior}[stage]

    def _modules_of_other_stages(self) -> list[nn.Module]:
        return [self._stage_module(s) for s in STAGES if s != self.config.stage]

    def get_optim_params(self):
        return self._stage_module(self.config.stage).parameters()

    @classmethod
    def from_trained(
        cls, path: str | Path, stages: tuple[str, ...], purpose: str, device: str = "cpu"
    ) -> "SlotMPCPolicy":
        """A checkpoint loaded for evaluation (on `device`, eval mode) whose `stages` must be trained."""
        policy = cls.from_pretrained(path).to(device).eval()
        policy.require_trained(stages, purpose)
        return policy

    def require_trained(self, stages: tuple[str, ...], purpose: str) -> None:
        """Raise a clear error if any of `stages` is not trained in this policy's weights (never trained, or
        trained before an earlier stage was trained again)."""
        missing = [s for s in stages if not self.trained_stages[STAGES.index(s)]]
        if missing:
            raise RuntimeError(
                f"{purpose} needs trained {', '.join(missing)} weights, but this checkpoint has none that "
                "fit its earlier stages (never trained, or trained before an earlier stage was retrained). "
                f"Train stage '{missing[0]}' and continue from its checkpoint with "
                "--policy.path=<previous run>/checkpoints/last/pretrained_model."
            )

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step: mark the current stage as trained and every
        later stage as untrained (they learned from the current stage's old weights)."""
        index = STAGES.index(self.config.stage)
        self.trained_stages[index] = True
        self.trained_stages[index + 1 :] = False

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, float]]:
        stage = self.config.stage
        if not self._prerequisites_checked:
            self.require_trained(PREREQUISITES[stage], f"Training stage '{stage}'")
            later = [s for s in STAGES[STAGES.index(stage) + 1 :] if self.trained_stages[STAGES.index(s)]]
            if later:
                logging.warning(
                    f"Training stage '{stage}' marks the trained {', '.join(later)} weights untrained: they "
                    f"fit the old {stage} weights. Train stage '{later[0]}' again before planning."
                )
            self._prerequisites_checked = True
        frames = batch[self.config.image_key]
        pad = batch.get(f"{self.config.image_key}_is_pad")
        goal = None
        if stage == "policy" and self.config.policy_goal_conditioned:  # the episode's last frame comes last
            frames, goal, pad = frames[:, :-1], frames[:, -1], None if pad is None else pad[:, :-1]
        valid = torch.ones(frames.shape[:2], dtype=torch.bool, device=frames.device) if pad is None else ~pad
        if stage == "savi":
            return self._savi_loss(batch, frames, valid)
        if ACTION not in batch:
            raise KeyError(f"Stage '{stage}' trains on actions, but the batch has no '{ACTION}' key.")
        actions = batch[ACTION]
        burn_in = self.config.slot_burn_in  # frames tracked before the clip, then dropped
        with torch.no_grad():
            slots = self.scene.encode_video(frames)[:, burn_in:]
        frames, valid = frames[:, burn_in:], valid[:, burn_in:]
        if stage == "dynamics":
            valid = valid[:, 1:]  # the targets are the frames after the seed frame
        if f"{ACTION}_is_pad" in batch:
            valid = valid & ~batch[f"{ACTION}_is_pad"]
        if stage == "dynamics":
            return self._dynamics_loss(slots, actions, frames, valid)
        if self.training and self.prior.input_normalization is not None:
            self.prior.input_normalization.observe(slots[valid])
        goal_slots = None if goal is None else self._goal_slots_of_clip(goal, slots)
        loss = masked_mse(self.prior(slots, goal_slots), actions, valid)
        return loss, {"action_loss": loss.item()}

    @torch.no_grad()
    def _goal_slots_of_clip(self, goal: Tensor, slots: Tensor) -> Tensor:
        """The goal image's (B, 3, S, S) slots for each step of a clip's slots (B, T, N, D), parsed as
        select_action parses them: from each step's slots, or once when parsed on their own."""
        steps = self.config.goal_tracking_steps
        sources = slots.unbind(1) if steps else slots[:, :1].unbind(1)
        goals = torch.stack([parse_goal(self.scene, goal, step, steps) for step in sources], dim=1)
        return goals.expand_as(slots)

    def _savi_loss(self, batch, frames, valid) -> tuple[Tensor, dict[str, float]]:
        """Reconstruction of the clip, plus the weakly supervised mask losses that are switched on."""
        config = self.config
        mask_weight, attention_weight = config.savi_mask_loss_weight, config.savi_attention_mask_loss_weight
        if attention_weight:
            slots, attention = self.scene.attend_video(frames)
        else:
            slots, attention = self.scene.encode_video(frames), None
        decoded = self.scene.decode(slots)
        loss = masked_mse(decoded.image, frames, valid)
        info = {"reconstruction_loss": loss.item()}
        for name, weight, masks in (
            ("mask_loss", mask_weight, decoded.slot_masks),
            ("attention_mask_loss", attention_weight, attention),
        ):
            if weight:
                ids = self._object_ids(batch, f"savi_{name}_weight")
                mask_loss = matched_mask_loss(
                    masks,
                    ids,
                    valid,
                    config.savi_mask_loss_unmatched,
                    config.savi_mask_loss_average,
                    config.savi_mask_loss_dice_weight,
                )
                loss = loss + weight * mask_loss
                info[name] = mask_loss.item()
        return loss, info

    def _object_ids(self, batch, weight_name: str) -> Tensor:
        key, weight = self.config.segmentation_key, getattr(self.config, weight_name)
        if key not in batch:
            raise KeyError(
                f"{weight_name}={weight} needs per-pixel object masks under '{key}', "
                "but the batch has none. Build the training dataset with `python -m dataset_builders ... "
                f"--masks`, or set --policy.{weight_name}=0."
            )
        groups = self.config.savi_mask_groups
        return batch[key] if groups is None else group_object_ids(batch[key], groups)

    def _dynamics_loss(self, slots, actions, frames, valid) -> tuple[Tensor, dict[str, float]]:
        """Roll cOCVP out from the first frame's slots; compare predicted slots and their decoded frames."""
        predicted, target = self.dynamics.rollout(slots[:, 0], actions), slots[:, 1:]
        metric = self.dynamics.change_metric
        if self.training:
            metric.observe((target - slots[:, :1])[valid])
        if self.config.slot_loss_metric == "whitened":
            whitening = metric.whitening(self.config.slot_whitening_eps)
            slot_loss = masked_mse(predicted @ whitening, target @ whitening, valid)
        else:
            slot_loss = masked_mse(predicted, target, valid)
        image_loss = masked_mse(self.scene.decode(predicted).image, frames[:, 1:], valid)
        loss = self.config.image_loss_weight * image_loss + self.config.slot_loss_weight * slot_loss
        return loss, {"image_loss": image_loss.item(), "slot_loss": slot_loss.item()}

    @classmethod
    def _load_as_safetensor(cls, model, model_file: str, map_location: str, strict: bool):
        """LeRobot's weight loading with clear errors; some untrained weights start afresh (`_starts_afresh`)."""
        return load_checkpoint(model, model_file, map_location, strict, model._starts_afresh)

    def _starts_afresh(self, name: str, weights: dict[str, Tensor], shape_differs: bool) -> bool:
        """Whether checkpoint weight `name` keeps this policy's initialisation instead: it belongs to a stage
        the checkpoint's `trained_stages` marks untrained, and that stage is the one this policy trains (so a
        stage starts from its configured initialisation) or the weight's shape differs (as in a savi
        checkpoint made on other actions)."""
        module = getattr(self, name.split(".", 1)[0], None)
        stage = next((stage for stage in STAGES if self._stage_module(stage) is module), None)
        if stage is None or weights["trained_stages"][STAGES.index(stage)]:
            return False
        return shape_differs or stage == self.config.stage

    def generate_model_card(self, *args, **kwargs) -> ModelCard:
        card = super().generate_model_card(*args, **kwargs)
        card.text += MODEL_CARD_NOTE
        return card

    # --- Acting ---------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start a new episode: forget the tracked slots and frames, the goal and the planner's warm start."""
        self._slots: Tensor | None = None
        self._last_frames: Tensor | None = None  # (B, slot_tracking_window, 3, S, S), when it is set
        self._goal: Tensor | None = None
        self._goal_slots: Tensor | None = None
        self.last_predicted_latents: Tensor | None = None
        self.planner.reset()

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """Observe the current frame and plan toward the goal: the planned actions (B, H, A)."""
        if self._slots is None:  # an episode's first step: check once that planning has what it needs
            needed = PREREQUISITES["policy"] + (("policy",) if self.planner.uses_prior else ())
            self.require_trained(
                tuple(dict.fromkeys(needed)), f"Planning with planner '{self.config.planner}'"
            )
            self._require_finite_weights()
            if self.planner.uses_prior:
                self._require_prior_statistics()
        frame, goal = observed_images(self.goal_picture(batch), self.config)
        self._slots = self._track(frame)
        if self.config.goal_tracking_steps or self._goal is None or not torch.equal(goal, self._goal):
            steps = self.config.goal_tracking_steps
            self._goal, self._goal_slots = goal.clone(), parse_goal(self.scene, goal, self._slots, steps)
        actions = self.planner.plan(self._slots, self._goal_slots)
        if self.config.save_predicted_video:
            self.last_predicted_latents = self.planner.imagine(self._slots, actions)
        return actions

    def _track(self, frame: Tensor) -> Tensor:
        """The slots (B, N, D) of the current frame (B, 3, S, S), tracked as config.slot_tracking_window says."""
        window = self.config.slot_tracking_window
        if window:
            first = self._last_frames is None
            previous = frame[:, None].expand(-1, window, -1, -1, -1) if first else self._last_frames
            self._last_frames = torch.cat([previous[:, 1:], frame[:, None]], dim=1)
            return self.scene.encode_video(self._last_frames)[:, -1]
        if self._slots is None:
            return track_episode(self.scene, frame[:, None], self.config)[:, 0]
        return self.scene.encode_frame(frame, self._slots)

    def _require_finite_weights(self) -> None:
        """A clear error for NaN or inf weights (a diverged training run), which planning would spread."""
        for name, weight in self.state_dict().items():
            if weight.is_floating_point() and not torch.isfinite(weight).all():
                raise RuntimeError(
                    f"The weight {name} of this checkpoint contains NaN or inf (a diverged training run?); "
                    "plan with an earlier checkpoint or retrain that stage."
                )

    def _require_prior_statistics(self) -> None:
        """A clear error for a prior set to normalise its input slots that never observed any."""
        normalization = self.prior.input_normalization
        if normalization is not None and not normalization.measured:
            choice = self.config.policy_input_normalization
            raise RuntimeError(
                f"policy_input_normalization is '{choice}', but this checkpoint's prior has no statistics of its "
                f"input slots (it was trained without them): drop --policy.policy_input_normalization={choice}, "
                "or train the policy stage with it."
            )

    @torch.no_grad()
    def decode_predicted_latents(self, latents: Tensor) -> Tensor:
        """lerobot-eval's predicted-video hook: latents (B, N, T, D) -> first env's frames, uint8 (T, H, W, 3)."""
        return decode_predicted_latents(self.scene, latents)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """Receding-horizon control: plan at every step and execute the first action (B, A)."""
        return timed_first_action(self, batch)

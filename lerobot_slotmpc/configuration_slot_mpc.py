"""Configuration of the Slot-MPC policy (`--policy.type=slot_mpc`)."""

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.optim.schedulers import CosineAnnealingWithWarmupSchedulerConfig, LRSchedulerConfig

from .config_errors import raised_as_config_errors
from .goal_image import GoalImageConfig
from .models.blocks import require_choice
from .models.mask_supervision import MASK_LOSS_AVERAGES, UNMATCHED_OBJECTS
from .models.savi import SLOT_INITS, TRANSITION_NORMS
from .models.slot_metric import INPUT_NORMALIZATIONS, SLOT_METRICS

STAGES = ("savi", "dynamics", "policy")
SCENE_MODELS = ("savi", "autoencoder")
PLANNERS = ("gradient", "mppi", "none")
# A frame offset past any episode's end: LeRobot clamps it to the episode's last frame (the prior's goal).
EPISODE_END = 100_000
PLAN_INITS = ("policy", "zeros")
OBJECTIVES = ("slot_l2", "slot_cosine", "mask_l2", "mask_iou")
PLANNING_DTYPES = ("float32", "bfloat16")
GRADIENT_OPTIMIZERS = ("sgd", "adam", "normalized")
COST_REDUCTIONS = ("sum", "mean")
MPPI_WEIGHTINGS = ("paper", "rescaled")


@PreTrainedConfig.register_subclass("slot_mpc")
@dataclass
class SlotMPCConfig(GoalImageConfig):
    """Slot-MPC: SAVi scene parsing, cOCVP dynamics, a slot policy prior and MPC toward a goal image.

    The three models are trained in stages with `lerobot-train` (`stage`), each stage starting from the
    previous stage's checkpoint (`--policy.path`). Defaults are the paper's settings. Inputs (image and goal
    image keys, image size) and action bounds are those of `GoalImageConfig`.
    """

    # --- What `forward` trains: "savi", then "dynamics" (frozen SAVi), then "policy" (frozen both).
    stage: str = "savi"

    # --- Scene parsing: SAVi, or the non-object-centric ablation ("autoencoder", one holistic latent).
    scene_model: str = "savi"
    num_slots: int = 4
    slot_dim: int = 128
    slot_mlp_dim: int = 256
    first_frame_iterations: int = 3
    iterations: int = 1
    slot_init: str = "learned"  # "learned": one vector per slot; "sampled": a shared learned Gaussian
    encoder_channels: int = 32
    encoder_layers: int = 4
    encoder_downsample: int = 1  # >1: the first log2(downsample) encoder convolutions have stride 2
    decoder_channels: int = 64
    decoder_broadcast_size: int = 8
    decoder_resolution: int | None = None  # decode at this size, then resize bilinearly; None: image_size
    decoder_conv_layers: int = 1  # 5x5 stride-1 convolutions after the decoder's upsampling ones
    transition_heads: int = 4
    transition_mlp_dim: int = 512
    # "post": the original SAVi's post-LN transition; "pre": PlaySlot's pre-LN one, whose slots tracked past
    # the training clip grew (norm 21 -> 81 over 48 frames, docs/short_cpu_runs), so planning over whole
    # episodes read slots unlike any it was trained on. Every profile uses "post".
    transition_norm: str = "post"
    autoencoder_latent_dim: int = 512

    # --- cOCVP dynamics.
    predictor_token_dim: int = 256
    predictor_layers: int = 4
    predictor_heads: int = 8
    predictor_head_dim: int = 64
    predictor_mlp_dim: int = 1024
    # Start cOCVP's output layer (its residual update of the slots) at zero, so that the untrained model
    # predicts slots held still; off: PyTorch's default initialisation, an update of about 0.5 per dim.
    predictor_zero_init_head: bool = False

    # --- Policy prior.
    policy_token_dim: int = 256
    policy_layers: int = 4
    policy_heads: int = 4
    policy_head_dim: int = 64
    policy_mlp_dim: int = 1024
    # How the prior normalises its input slots, by statistics of its training slots (recorded in training,
    # saved with the weights; `slot_whitening_eps`): "none" (the paper's raw slots); "whitened", by their
    # mean and covariance pooled over slots; "per_slot", each slot index by its own mean and standard
    # deviation (SAVi's learned initialisations keep each kind of object in its slot), so that what varies
    # within a slot, such as a small object's position, is not swamped by the differences between slots.
    # cpu profile, button-press-v3 (docs/cpu_profile, sessions 23-24), prior alone on 50 validation episodes
    # against the raw prior's 23: on 4-frame clips, "whitened" or "per_slot" gave 0 on slots tracked from
    # the episode's start and 24 over the last 4 frames; on single frames parsed afresh (policy_frames=1,
    # slot_tracking_window=1), "per_slot" 29 (without it 22). That profile's prior uses "per_slot".
    policy_input_normalization: str = "none"
    # The prior also reads the goal image's slots (parsed as `goal_tracking_steps` says, from the current
    # slots), learning from each demonstration frame with its episode's last frame as the goal, the goal an
    # evaluation episode shows. Off: the paper's prior, which sees the current slots only. cpu profile,
    # button-press-v3 (docs/cpu_profile, session 24), per-slot standardised prior on afresh slots: 50/50
    # validation episodes against 29/50 without the goal; the cpu profiles of button-press-v3 and lever-pull-v3
    # (17/50 against 6/50 for the previous prior, session 25) use it; on stack it grasped no cube where the
    # previous prior grasped 5 of 50 (session 26), so the robosuite profiles keep that one.
    policy_goal_conditioned: bool = False

    # --- Training clips and losses.
    savi_frames: int = 8
    dynamics_horizon: int = 8  # predicted frames after one seed frame
    policy_frames: int = 4
    # Frames SAVi tracks before each dynamics and policy training clip (the dataset's earlier frames; the
    # first frame repeated at an episode's start), so that these stages learn from slots past SAVi's
    # first-frame transient, as select_action's slots tracked from the episode's start are. 0: each clip is
    # parsed from its own first frame, as in the paper.
    slot_burn_in: int = 0
    image_loss_weight: float = 1.0
    slot_loss_weight: float = 1.0
    # How cOCVP's slot loss measures an error: "euclidean" (the paper's MSE), or "whitened" (in units of
    # how the training slots move over the horizon, so that the rare directions in which an object such as
    # the hand moves weigh as much as the few in which the slots change most). `slot_whitening_eps` adds
    # that fraction of the change spectrum's mean to each of its eigenvalues.
    slot_loss_metric: str = "euclidean"
    slot_whitening_eps: float = 0.01
    # Weak supervision, off in the paper: weight of an auxiliary SAVi loss that pulls each slot's mask
    # toward the simulator object mask matched to it (per-pixel object ids under `segmentation_key`,
    # recorded by `python -m dataset_builders ... --masks`). Planning still needs only camera frames.
    savi_mask_loss_weight: float = 0.0
    # The same loss on Slot Attention's last attention over the encoder's feature grid (SAVi only): it
    # teaches the corrector to assign each frame's pixels to objects, not only the decoder to draw them.
    savi_attention_mask_loss_weight: float = 0.0
    # In both losses, the objects left over when a frame has more objects than slots: "unsupervised", or
    # "best_slot" (each joins the slot that fits it best, so no slot covers an unmatched background for free).
    savi_mask_loss_unmatched: str = "unsupervised"
    # ... and how their terms are averaged: "object" (each object alike, so a small object's pixels weigh
    # more) or "pixel" (a segmentation cross-entropy, every pixel alike).
    savi_mask_loss_average: str = "object"
    # ... and the weight of a soft Dice term added to each object's (0: off), which penalises a slot's mask
    # for spreading beyond its object in proportion to the object's size, as the log probability does not.
    savi_mask_loss_dice_weight: float = 0.0
    # ... and what they supervise: None, each simulator object (the ids of the dataset's
    # meta/slotmpc_masks.json) on its own; or, per id, the target it joins, e.g. [0, 0, 1, 1, 2, 3] for
    # [background, table, robot arm, gripper, cube A, cube B]: scene, robot and each cube, as many targets as
    # slots, so that the matching cannot leave the small task objects over.
    savi_mask_groups: list[int] | None = None
    segmentation_key: str = "observation.segmentation"

    # --- Optimisation (Adam; the paper's per-stage settings).
    savi_lr: float = 1e-4
    savi_warmup_steps: int = 4000
    dynamics_lr: float = 2e-4
    policy_lr: float = 3e-4
    grad_clip_norm: float = 0.05  # SAVi and cOCVP
    policy_grad_clip_norm: float = 10.0

    # --- Planning in `select_action`.
    planner: str = "gradient"
    # How select_action tracks the current slots: 0, from the episode's first frame on (the paper's); k > 0,
    # at every step afresh over the last k frames (the first frame repeated before the episode's start), so
    # that they are the slots cOCVP and the prior train on (k = slot_burn_in + 1: a clip's seed slots). On the
    # cpu profile's button-press model, k = 9 cut the prior's action error on validation demonstrations from
    # 1.52 to 0.22 (mean squared) and left success on 20 validation episodes as it was (prior 7/20 against
    # 6/20, gradient MPC 6/20 against 7/20). It costs k frame encodings a step (paper sizes, one thread,
    # 2-core AMD EPYC: gradient MPC 369 -> 535 ms, the prior alone 26 -> 194 ms). k = 1 parses every frame
    # on its own, as a prior trained with policy_frames=1 saw them (button-press's cpu profile uses it:
    # 29/50 validation episodes against 23/50, docs/cpu_profile); the other profiles keep 0.
    slot_tracking_window: int = 0
    # How select_action parses the goal image: 0, on its own once per episode (the paper's); k > 0, fed k
    # times to SAVi's tracker from the current slots at every step, so that goal slots and predicted slots
    # share the tracking state (the planning horizon is the natural k).
    goal_tracking_steps: int = 0
    plan_init: str = "policy"  # the policy prior rolled out through the dynamics, or zeros
    objective: str = "slot_l2"
    # The objective's reduction over matched slots and their features: "sum" (the paper's squared norm) or
    # "mean" (the sum divided by the number of terms, so the cost scale does not grow with slot or mask size).
    cost_reduction: str = "sum"
    # The slot objectives' metric: "euclidean" (the paper's), or "whitened": slots matched and compared in
    # units of how they moved in cOCVP's training data (its recorded statistics, `slot_whitening_eps`).
    cost_metric: str = "euclidean"
    gradient_horizon: int = 8
    gradient_iterations: int = 3  # 0: the initial plan unchanged
    gradient_step_size: float = 1e-3  # the learning rate of every gradient_optimizer
    # How each iteration steps the actions (then clipped to the bounds): "sgd", the paper's a <- a - lr g;
    # "adam", Adam started afresh at every plan; "normalized", a <- a - lr g / |g|, |g| over each plan (H, A).
    gradient_optimizer: str = "sgd"
    mppi_horizon: int = 15
    mppi_iterations: int = 5
    mppi_samples: int = 64
    mppi_elites: int = 16
    mppi_policy_samples: int = 16
    mppi_min_std: float = 0.05
    mppi_max_std: float = 2.0
    mppi_temperature: float = 1.0
    # Elite weights: "paper", exp(-temperature J) of the raw cost J (the paper's, normalised as a softmax);
    # "rescaled", the same after rescaling each plan's elite costs to [0, 1], so that the best elite weighs
    # exp(temperature) times the worst whatever the cost scale.
    mppi_weighting: str = "paper"
    # Precision of the dynamics and prior copies the planner rolls out ("bfloat16" cut planning time by a
    # quarter to 40% on a 2-core AVX512-BF16 CPU; slots, costs and actions stay float32).
    planning_dtype: str = "float32"
    # Run each of the planner's rollouts as one graph compiled with torch.compile (static shapes; compiled at
    # the first plan of each batch size, which takes minutes on a CPU). See the README's planning speed.
    compile_planner: bool = False
    # Keep the slots the planner expects after each executed action; lerobot-eval then writes
    # <videos_dir>/pred_episode_<n>.mp4 (first environment of each batch) next to the real rollout.
    save_predicted_video: bool = False

    def __post_init__(self):
        with raised_as_config_errors():
            super().__post_init__()
            for name, value, choices in (
                ("stage", self.stage, STAGES),
                ("scene_model", self.scene_model, SCENE_MODELS),
                ("slot_init", self.slot_init, SLOT_INITS),
                ("transition_norm", self.transition_norm, TRANSITION_NORMS),
                ("planner", self.planner, PLANNERS),
                ("plan_init", self.plan_init, PLAN_INITS),
                ("objective", self.objective, OBJECTIVES),
                ("cost_reduction", self.cost_reduction, COST_REDUCTIONS),
                ("gradient_optimizer", self.gradient_optimizer, GRADIENT_OPTIMIZERS),
                ("mppi_weighting", self.mppi_weighting, MPPI_WEIGHTINGS),
                ("planning_dtype", self.planning_dtype, PLANNING_DTYPES),
                ("savi_mask_loss_unmatched", self.savi_mask_loss_unmatched, UNMATCHED_OBJECTS),
                ("savi_mask_loss_average", self.savi_mask_loss_average, MASK_LOSS_AVERAGES),
                ("slot_loss_metric", self.slot_loss_metric, SLOT_METRICS),
                ("cost_metric", self.cost_metric, SLOT_METRICS),
                ("policy_input_normalization", self.policy_input_normalization, INPUT_NORMALIZATIONS),
            ):
                require_choice(name, value, choices)
            self._check_counts()
            for name in (
                "savi_mask_loss_weight",
                "savi_attention_mask_loss_weight",
                "savi_mask_loss_dice_weight",
            ):
                if getattr(self, name) < 0:
                    raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}.")
            if self.savi_mask_groups is not None and min(self.savi_mask_groups, default=-1) < 0:
                raise ValueError(
                    f"savi_mask_groups gives each mask id the target it joins (ids 0, 1, ...), got "
                    f"{self.savi_mask_groups}: list one non-negative target per id, e.g. [0, 0, 1, 1, 2, 3]."
                )
            if self.cost_metric == "whitened" and not self.objective.startswith("slot_"):
                raise ValueError(
                    f"cost_metric=whitened measures slots, but objective '{self.objective}' compares decoded "
                    "masks: use a slot_* objective or cost_metric=euclidean."
                )
            if self.slot_whitening_eps <= 0:
                raise ValueError(f"slot_whitening_eps must be > 0, got {self.slot_whitening_eps}.")
            if self.savi_attention_mask_loss_weight and self.scene_model != "savi":
                raise ValueError(
                    f"savi_attention_mask_loss_weight supervises Slot Attention, which scene_model "
                    f"'{self.scene_model}' does not have: use scene_model=savi or set the weight to 0."
                )

    def _check_counts(self) -> None:
        counts = ("gradient_iterations", "slot_burn_in", "slot_tracking_window", "goal_tracking_steps")
        for name in (*counts, "decoder_conv_layers"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be at least 0, got {getattr(self, name)}.")
        for name in ("mppi_iterations", "gradient_horizon", "mppi_horizon"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}.")
        for name in ("mppi_elites", "mppi_policy_samples"):
            if getattr(self, name) > self.mppi_samples:
                raise ValueError(
                    f"{name} ({getattr(self, name)}) must not exceed mppi_samples ({self.mppi_samples})."
                )

    # --- Temporal windows requested from the dataset, per stage.
    @property
    def observation_delta_indices(self) -> list[int]:
        if self.stage == "savi":
            return list(range(self.savi_frames))
        if self.stage == "dynamics":
            return list(range(-self.slot_burn_in, self.dynamics_horizon + 1))
        clip = list(range(-self.slot_burn_in, self.policy_frames))
        return clip + [EPISODE_END] if self.policy_goal_conditioned else clip

    @property
    def action_delta_indices(self) -> list[int] | None:
        steps = {"savi": None, "dynamics": self.dynamics_horizon, "policy": self.policy_frames}[self.stage]
        return None if steps is None else list(range(steps))

    @property
    def drop_n_last_frames(self) -> int:
        """Start no training window so late in an episode that it would run past the episode's end (the goal
        frame of a goal-conditioned prior is the episode's end by construction)."""
        return len([i for i in self.observation_delta_indices if i != EPISODE_END]) - 1

    def get_optimizer_preset(self) -> AdamConfig:
        if self.stage == "policy":
            return AdamConfig(lr=self.policy_lr, grad_clip_norm=self.policy_grad_clip_norm)
        lr = self.savi_lr if self.stage == "savi" else self.dynamics_lr
        return AdamConfig(lr=lr, grad_clip_norm=self.grad_clip_norm)

    def get_scheduler_preset(self) -> LRSchedulerConfig | None:
        if self.stage == "policy":
            return None
        warmup = self.savi_warmup_steps if self.stage == "savi" else 0
        return CosineAnnealingWithWarmupSchedulerConfig(num_warmup_steps=warmup)

"""Configuration of the Slot-MPC policy (`--policy.type=slot_mpc`)."""

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.optim.schedulers import CosineAnnealingWithWarmupSchedulerConfig, LRSchedulerConfig
from lerobot.utils.constants import OBS_IMAGE, OBS_IMAGES

STAGES = ("savi", "dynamics", "policy")
SCENE_MODELS = ("savi", "autoencoder")
PLANNERS = ("gradient", "mppi", "none")
PLAN_INITS = ("policy", "zeros")
OBJECTIVES = ("slot_l2", "slot_cosine", "mask_l2", "mask_iou")


@PreTrainedConfig.register_subclass("slot_mpc")
@dataclass
class SlotMPCConfig(PreTrainedConfig):
    """Slot-MPC: SAVi scene parsing, cOCVP dynamics, a slot policy prior and MPC toward a goal image.

    The three models are trained in stages with `lerobot-train` (`stage`), each stage starting from the
    previous stage's checkpoint (`--policy.path`). Defaults are the paper's settings.
    """

    # --- What `forward` trains: "savi", then "dynamics" (frozen SAVi), then "policy" (frozen both).
    stage: str = "savi"

    # --- Inputs and outputs.
    image_key: str = OBS_IMAGE
    goal_image_key: str = f"{OBS_IMAGES}.goal"
    image_size: int = 64
    # Actions are used as they come (in [action_low, action_high]); no dataset statistics are involved,
    # so the scaling is identical in every stage whatever dataset a stage trains on.
    action_low: float = -1.0
    action_high: float = 1.0
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.IDENTITY,
            "ENV": NormalizationMode.IDENTITY,
            "ACTION": NormalizationMode.IDENTITY,
        }
    )

    # --- Scene parsing: SAVi, or the non-object-centric ablation ("autoencoder", one holistic latent).
    scene_model: str = "savi"
    num_slots: int = 4
    slot_dim: int = 128
    slot_mlp_dim: int = 256
    first_frame_iterations: int = 3
    iterations: int = 1
    encoder_channels: int = 32
    encoder_layers: int = 4
    decoder_channels: int = 64
    decoder_broadcast_size: int = 8
    transition_heads: int = 4
    transition_mlp_dim: int = 512
    autoencoder_latent_dim: int = 512

    # --- cOCVP dynamics.
    predictor_token_dim: int = 256
    predictor_layers: int = 4
    predictor_heads: int = 8
    predictor_head_dim: int = 64
    predictor_mlp_dim: int = 1024

    # --- Policy prior.
    policy_token_dim: int = 256
    policy_layers: int = 4
    policy_heads: int = 4
    policy_head_dim: int = 64
    policy_mlp_dim: int = 1024

    # --- Training clips and losses.
    savi_frames: int = 8
    dynamics_horizon: int = 8  # predicted frames after one seed frame
    policy_frames: int = 4
    image_loss_weight: float = 1.0
    slot_loss_weight: float = 1.0

    # --- Optimisation (Adam; the paper's per-stage settings).
    savi_lr: float = 1e-4
    savi_warmup_steps: int = 4000
    dynamics_lr: float = 2e-4
    policy_lr: float = 3e-4
    grad_clip_norm: float = 0.05  # SAVi and cOCVP
    policy_grad_clip_norm: float = 10.0

    # --- Planning in `select_action`.
    planner: str = "gradient"
    plan_init: str = "policy"  # the policy prior rolled out through the dynamics, or zeros
    objective: str = "slot_l2"
    gradient_horizon: int = 8
    gradient_iterations: int = 3
    gradient_step_size: float = 1e-3
    mppi_horizon: int = 15
    mppi_iterations: int = 5
    mppi_samples: int = 64
    mppi_elites: int = 16
    mppi_policy_samples: int = 16
    mppi_min_std: float = 0.05
    mppi_max_std: float = 2.0
    mppi_temperature: float = 1.0
    # Keep the slots the planner expects after each executed action; lerobot-eval then writes
    # <videos_dir>/pred_episode_<n>.mp4 (first environment of each batch) next to the real rollout.
    save_predicted_video: bool = False
    # When set, select_action appends {"seconds", "batch_size"} per call to this JSON-lines file, e.g.
    # <eval output_dir>/planning_times.jsonl, which `python -m lerobot_slotmpc.evaluation.report` reads.
    planning_log: str | None = None

    def __post_init__(self):
        super().__post_init__()
        for name, value, choices in (
            ("stage", self.stage, STAGES),
            ("scene_model", self.scene_model, SCENE_MODELS),
            ("planner", self.planner, PLANNERS),
            ("plan_init", self.plan_init, PLAN_INITS),
            ("objective", self.objective, OBJECTIVES),
        ):
            if value not in choices:
                raise ValueError(f"Unknown {name} '{value}': choose one of {', '.join(choices)}.")
        if self.normalization_mapping.get("ACTION") is not NormalizationMode.IDENTITY:
            raise ValueError(
                "Slot-MPC uses actions in their own units bounded by action_low/action_high; ACTION "
                "normalization must be IDENTITY so the scaling cannot change between training stages."
            )
        if not self.action_low < self.action_high:
            raise ValueError(
                f"action_low ({self.action_low}) must be below action_high ({self.action_high})."
            )
        if min(self.gradient_iterations, self.mppi_iterations, self.gradient_horizon, self.mppi_horizon) < 1:
            raise ValueError("planner horizons and iteration counts must be at least 1.")
        if self.mppi_elites > self.mppi_samples or self.mppi_policy_samples > self.mppi_samples:
            raise ValueError("mppi_elites and mppi_policy_samples must not exceed mppi_samples.")

    # --- Temporal windows requested from the dataset, per stage.
    @property
    def observation_delta_indices(self) -> list[int]:
        frames = {
            "savi": self.savi_frames,
            "dynamics": self.dynamics_horizon + 1,
            "policy": self.policy_frames,
        }
        return list(range(frames[self.stage]))

    @property
    def action_delta_indices(self) -> list[int] | None:
        steps = {"savi": None, "dynamics": self.dynamics_horizon, "policy": self.policy_frames}[self.stage]
        return None if steps is None else list(range(steps))

    @property
    def reward_delta_indices(self) -> None:
        return None

    @property
    def drop_n_last_frames(self) -> int:
        """Start no training window so late in an episode that it would run past the episode's end."""
        return len(self.observation_delta_indices) - 1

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

    def validate_features(self) -> None:
        """Keep only the camera image as input and check it against the configured image size."""
        features = self.input_features or {}
        image = features.get(self.image_key)
        if image is None or image.type is not FeatureType.VISUAL:
            raise ValueError(
                f"Slot-MPC needs the image feature '{self.image_key}', but the inputs are "
                f"{sorted(features)}. Build the dataset with `python -m dataset_builders`, or point "
                "--policy.image_key at the dataset's camera key."
            )
        expected = (3, self.image_size, self.image_size)
        if tuple(image.shape) != expected:
            raise ValueError(
                f"Image feature '{self.image_key}' has shape {tuple(image.shape)} but the model expects "
                f"{expected}. Rebuild the dataset with --image-size {self.image_size} or set "
                f"--policy.image_size={image.shape[-1]}."
            )
        self.input_features = {self.image_key: image}

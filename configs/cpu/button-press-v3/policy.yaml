# Stage 3 of the `cpu` profile on button-press-v3: the policy prior on expert demonstrations.
dataset:
  repo_id: local/button-press-v3_expert
  root: data/button-press-v3/expert
policy:
  path: outputs/cpu/button-press-v3/dynamics/checkpoints/last/pretrained_model
  stage: policy
  # The prior learns from clips parsed from their own first frame (the paper's; SAVi and cOCVP keep 8).
  # Priors on the profile's SAVi, 400 steps, 50 evaluation episodes (docs/cpu_profile/levers): 25, 22, 22
  # against 15, 0, 0 with 8 earlier frames tracked (seeds 1000, 2, 3), in half the training time.
  slot_burn_in: 0
  # The prior reads the slots of each frame parsed on its own: it learns from single frames (128 a batch,
  # the frames of 32 clips of 4), each slot index standardised by its training slots' statistics, and
  # select_action parses every frame afresh (a window of 1). Validation split, prior alone, 400 steps
  # (docs/cpu_profile, session 24): 29/50 against 23/50 for 4-frame clips read as tracked from the episode's
  # start (p = 0.39); the same without the standardisation 22/50. Its first x action follows the button's x
  # (correlation 0.75), where the clip-trained prior's is the same in every episode.
  policy_frames: 1
  policy_input_normalization: per_slot
  slot_tracking_window: 1
  # ... and it reads the goal image's slots too, learning toward each demonstration's last frame: 50/50
  # validation episodes against 29/50 without them (p = 1e-6); the band of button positions is gone.
  policy_goal_conditioned: true
  # Gradient MPC keeps the paper's step (savi.yaml), chosen on the validation split for the prior on the
  # 7200-step SAVi (docs/cpu_profile/button-press-v3_validation_session39): every step tried solves 20/20, and
  # the paper's alone raises the highest reward above the prior's (17 / 3, p = 0.0026; Adam 0.002 9 / 11,
  # Adam 0.005 12 / 8). On the evaluation split 50/50 as the prior (35 / 15, p = 0.0066). Sessions 36-38 chose
  # Adam (0.005 on the 2400-step SAVi, 0.002 on the 4800-step one: button-press-v3_validation_session36, 38).
batch_size: 128
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/button-press-v3/policy
job_name: cpu_button-press-v3_policy
wandb:
  enable: false

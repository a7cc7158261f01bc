# Stage 3 of the `cpu` profile on square_d1: the policy prior on expert demonstrations.
dataset:
  repo_id: local/square_d1_expert
  root: data/square_d1/expert
policy:
  path: outputs/cpu/square_d1/dynamics/checkpoints/last/pretrained_model
  stage: policy
  # The prior as button-press-v3's validation split chose it (configs/cpu/button-press-v3/policy.yaml,
  # docs/cpu_profile, sessions 22-24), carried over rather than chosen again on square_d1: it learns from
  # single frames parsed afresh (no burn-in, 128 a batch), per-slot standardised, read with the goal image's
  # slots; select_action parses every frame afresh.
  slot_burn_in: 0
  policy_frames: 1
  policy_input_normalization: per_slot
  slot_tracking_window: 1
  policy_goal_conditioned: true
batch_size: 128
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/square_d1/policy
job_name: cpu_square_d1_policy
wandb:
  enable: false

# Stage 3 of the `cpu` profile on stack: the policy prior on expert demonstrations.
dataset:
  repo_id: local/stack_expert
  root: data/stack/expert
policy:
  path: outputs/cpu/stack/dynamics/checkpoints/last/pretrained_model
  stage: policy
  # The prior learns from 4-frame clips tracked after 8 burn-in frames, without the goal (the profile's
  # savi.yaml). Button-press-v3's choice (single frames parsed afresh, per-slot standardised,
  # goal-conditioned) was tried on stack in session 26 on the same SAVi and cOCVP and dropped: it grasped
  # no cube on the validation split (this prior 2 of 20, a higher staged reward in 19 of them) nor on the
  # 50 evaluation episodes (this prior 5; docs/cpu_profile/stack).
batch_size: 32
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/stack/policy
job_name: cpu_stack_policy
wandb:
  enable: false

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
batch_size: 32
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/button-press-v3/policy
job_name: cpu_button-press-v3_policy
wandb:
  enable: false

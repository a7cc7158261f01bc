# Stage 3 of the `cpu` profile on square_d1: the policy prior on expert demonstrations.
dataset:
  repo_id: local/square_d1_expert
  root: data/square_d1/expert
policy:
  path: outputs/cpu/square_d1/dynamics/checkpoints/last/pretrained_model
  stage: policy
batch_size: 32
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/square_d1/policy
job_name: cpu_square_d1_policy
wandb:
  enable: false

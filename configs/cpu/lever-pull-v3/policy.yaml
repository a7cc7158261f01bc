# Stage 3 of the `cpu` profile on lever-pull-v3: the policy prior on expert demonstrations.
dataset:
  repo_id: local/lever-pull-v3_expert
  root: data/lever-pull-v3/expert
policy:
  path: outputs/cpu/lever-pull-v3/dynamics/checkpoints/last/pretrained_model
  stage: policy
batch_size: 32
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/lever-pull-v3/policy
job_name: cpu_lever-pull-v3_policy
wandb:
  enable: false

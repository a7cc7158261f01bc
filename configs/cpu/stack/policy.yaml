# Stage 3 of the `cpu` profile on stack: the policy prior on expert demonstrations.
dataset:
  repo_id: local/stack_expert
  root: data/stack/expert
policy:
  path: outputs/cpu/stack/dynamics/checkpoints/last/pretrained_model
  stage: policy
batch_size: 32
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/stack/policy
job_name: cpu_stack_policy
wandb:
  enable: false

# The GC-BC baseline in the `cpu` profile on lever-pull-v3, on the same expert demonstrations as the prior.
dataset:
  repo_id: local/lever-pull-v3_expert
  root: data/lever-pull-v3/expert
policy:
  type: gcbc
  push_to_hub: false
batch_size: 64
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/lever-pull-v3/gcbc
job_name: cpu_lever-pull-v3_gcbc
wandb:
  enable: false

# The GC-BC baseline in the `cpu` profile on square_d1, on the same expert demonstrations as the prior.
dataset:
  repo_id: local/square_d1_expert
  root: data/square_d1/expert
policy:
  type: gcbc
  push_to_hub: false
batch_size: 64
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/square_d1/gcbc
job_name: cpu_square_d1_gcbc
wandb:
  enable: false

# The GC-BC baseline in the `cpu` profile on stack, on the same expert demonstrations as the prior.
dataset:
  repo_id: local/stack_expert
  root: data/stack/expert
policy:
  type: gcbc
  push_to_hub: false
batch_size: 64
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/stack/gcbc
job_name: cpu_stack_gcbc
wandb:
  enable: false

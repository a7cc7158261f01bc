# Stage 2 of the `cpu` profile on stack: cOCVP on random-exploration data, SAVi frozen.
dataset:
  repo_id: local/stack_random
  root: data/stack/random
policy:
  path: outputs/cpu/stack/savi/checkpoints/last/pretrained_model
  stage: dynamics
batch_size: 16
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/stack/dynamics
job_name: cpu_stack_dynamics
wandb:
  enable: false

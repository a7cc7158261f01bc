# The GC-BC baseline in the `cpu` profile on stack, on the same expert demonstrations as the prior.
dataset:
  repo_id: local/stack_expert
  root: data/stack/expert
policy:
  type: gcbc
  push_to_hub: false
batch_size: 64
num_workers: 2
# Session 47 (docs/cpu_profile/stack/training_length): these 2000 steps solve 1 of the 50 evaluation
# episodes, the first stack success of any row, and grasp a cube in 6 (mean highest staged reward 0.121);
# the pages' recipe, --gcbc-steps 500, grasped in none (session 32's page, another CPU).
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/stack/gcbc
job_name: cpu_stack_gcbc
wandb:
  enable: false

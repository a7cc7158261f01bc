# Stage 3 of Slot-MPC on stack at the paper's settings: the policy prior on expert demonstrations.
# lerobot-train --config_path=configs/stack/policy.yaml
dataset:
  repo_id: local/stack_expert
  root: data/stack/expert
policy:
  path: outputs/stack/dynamics/checkpoints/last/pretrained_model
  stage: policy
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/stack/policy
job_name: stack_policy
wandb:
  enable: false

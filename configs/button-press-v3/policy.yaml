# Stage 3 of Slot-MPC on button-press-v3 at the paper's settings: the policy prior on expert demonstrations.
# lerobot-train --config_path=configs/button-press-v3/policy.yaml
dataset:
  repo_id: local/button-press-v3_expert
  root: data/button-press-v3/expert
policy:
  path: outputs/button-press-v3/dynamics/checkpoints/last/pretrained_model
  stage: policy
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/button-press-v3/policy
job_name: button-press-v3_policy
wandb:
  enable: false

# The GC-BC baseline on stack: behaviour cloning on the expert demonstrations Slot-MPC's prior learns from,
# with goal images relabelled in hindsight. lerobot-train --config_path=configs/stack/gcbc.yaml
dataset:
  repo_id: local/stack_expert
  root: data/stack/expert
policy:
  type: gcbc
  push_to_hub: false
  goal_horizon: 128  # robosuite demonstrations run longer than Meta-World's
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/stack/gcbc
job_name: stack_gcbc
wandb:
  enable: false

# The GC-BC baseline on button-press-v3: behaviour cloning on the expert demonstrations Slot-MPC's prior learns from,
# with goal images relabelled in hindsight. lerobot-train --config_path=configs/button-press-v3/gcbc.yaml
dataset:
  repo_id: local/button-press-v3_expert
  root: data/button-press-v3/expert
policy:
  type: gcbc
  push_to_hub: false
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/button-press-v3/gcbc
job_name: button-press-v3_gcbc
wandb:
  enable: false

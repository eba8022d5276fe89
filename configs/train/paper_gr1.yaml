# The paper's RoboCasa GR1 Tabletop recipe (Appendix table for GR1), for core_gr1: 200K
# steps at an effective batch of 128, AdamW, 5K warmup steps then cosine to 5e-7, action
# model LR 1e-4, VLM/interface LR 1e-5, base LR 4e-5, clip 1.0, weight decay 1e-8, seed
# 42 (8 x H200 in the paper). It differs from paper_libero.yaml in steps, the cosine's
# floor and the base LR only.
policy: core_gr1
init: random
steps: 200000
batch: 128
lr_action: 1.0e-4
lr_backbone: 1.0e-5
lr_base: 4.0e-5
weight_decay: 1.0e-8
warmup_steps: 5000
schedule: cosine
min_lr: 5.0e-7
clip: 1.0
seed: 42
device: auto
checkpoint_every: 5000
keep_checkpoints: 3
log_every: 50

# The paper's LIBERO recipe (Appendix table "Implementation and reproducibility details
# for LIBERO"), for core_libero: 100K steps at an effective batch of 128, AdamW, 5K warmup
# steps then cosine to 1e-6, action model LR 1e-4, VLM/interface LR 1e-5, base LR
# 2.5e-5, clip 1.0, weight decay 1e-8, seed 42 (the paper trains on 8 x H200; `batch` is
# split over torchrun processes). Depth dropout 0.2 and the routing-loss weights (0.01 /
# 0.01) are the policy config's. The paper's "Checkpoint selection: final checkpoint".
policy: core_libero
init: random
steps: 100000
batch: 128
lr_action: 1.0e-4
lr_backbone: 1.0e-5
lr_base: 2.5e-5
weight_decay: 1.0e-8
warmup_steps: 5000
schedule: cosine
min_lr: 1.0e-6
clip: 1.0
seed: 42
device: auto
checkpoint_every: 5000
keep_checkpoints: 3
log_every: 50

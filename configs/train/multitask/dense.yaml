# Issue 22 item 3, checkpoint `dense_multitask`: the dense Action DiT baseline (one FFN per
# layer, no routing, RGB + language + state; configs/policies/dense_tiny.yaml), trained on
# both tasks at once (--data fold_clothes and --data pick_vegetables, each frame with its
# dataset's prompt). Also step 1 of CoRE-VLA's recipe (multitask/core_from_dense.yaml).
# Same data, schedule and budget (10k steps x batch 32) as multitask/naive_depth.yaml;
# the keys below are the shipped fold checkpoint's recipe (docs/training.md: horizon 50,
# expert targets, state noise, sensor holes, creep cut) with appearance augmentation.
# The sequence of commands and the copy to policy/weights/: docs/training.md, "The
# multi-task checkpoints".
policy: dense_tiny
policy_overrides:
  horizon: 50
  samples: 4          # deployed: the chunk is the mean of 4 flow draws (policy/README.md)
init: random
steps: 10000
batch: 32
# Vegetables are few (the paper: 44 demos against 1.3K clothes): each dataset's share of a
# batch is proportional to the square root of its frames (stack/train/mix.py), so every
# batch holds vegetables frames while clothes still fill most of it.
mix_power: 0.5
lr_action: 3.0e-4
lr_backbone: 3.0e-4
lr_base: 3.0e-4
weight_decay: 1.0e-8
warmup_steps: 500
schedule: cosine
min_lr: 1.0e-6
clip: 1.0
ema: 0.999
action_stream: target
state_noise: 0.04
sensor_holes: 0.5
creep_speed: 0.05
jitter_brightness: 0.4
jitter_contrast: 0.4
jitter_saturation: 0.5
jitter_hue: 0.1
crop_scale: 0.8
seed: 0
device: auto
threads: 1
checkpoint_every: 500
keep_checkpoints: 2
log_every: 50
rerun: true

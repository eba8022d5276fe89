# Issue 22 item 3, checkpoint `core_multitask`: CoRE-VLA by the paper's recipe, step 2.
# `init` is multitask/dense.yaml's final checkpoint (the dense_multitask baseline itself),
# converted (policy/convert.py: its FFN copied into each of the 4 general experts of
# CoRE layers 1 and 3; fresh modality experts (2), selectors, routers, depth projector)
# and trained on with depth and modality dropout (p_drop 0.2, core_tiny.yaml) on the same
# data with the same mixing. This stage: 5k steps x batch 32 (half the dense budget), at
# core_from_dense.yaml's rates; the checkpoint's whole budget is the dense 10k + 5k.
# The sequence of commands: docs/training.md, "The multi-task checkpoints".
policy: core_tiny
policy_overrides:
  horizon: 50
  samples: 4          # deployed: the chunk is the mean of 4 flow draws (policy/README.md)
init: runs/train/multitask/dense/final
steps: 5000
batch: 32
mix_power: 0.5        # as multitask/dense.yaml: shares proportional to sqrt(frames)
lr_action: 2.0e-4
lr_backbone: 5.0e-5
lr_base: 3.0e-4
weight_decay: 1.0e-8
warmup_steps: 250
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

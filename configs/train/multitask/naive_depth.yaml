# Issue 22 item 3, checkpoint `naive_depth_multitask`: the paper's naive depth variant
# (ablation rows 3-4): task-intent routing over general experts with the depth tokens
# concatenated into the condition, but no modality experts and no modality dropout
# (configs/policies/core_tiny_naive_depth.yaml: n_modality 0, p_drop 0). It trains with
# depth on every frame that has it, so it is expected to drop when depth is removed at
# inference. Trained from random weights on both tasks with multitask/dense.yaml's data,
# schedule and budget (10k steps x batch 32): the two differ only in the model and depth.
# The sequence of commands: docs/training.md, "The multi-task checkpoints".
policy: core_tiny_naive_depth
policy_overrides:
  # CoRE-VLA's 4 general experts (configs/policies/core_tiny.yaml) and no modality
  # experts, as the paper's rows 3-4 keep row 11's general experts and drop its modality
  # ones (8 + 0 against 8 + 4). core_tiny_naive_depth.yaml itself has 8 general experts.
  n_general: 4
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

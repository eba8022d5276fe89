# The dense ablation (configs/policies/dense_tiny.yaml: one FFN, no routing, RGB only)
# with the same data, schedule and budget as core_tiny, for a fair comparison. It is
# also step 1 of the paper's recipe (configs/train/core_from_dense.yaml is step 2).
policy: dense_tiny
init: random
steps: 10000
batch: 32
lr_action: 3.0e-4
lr_backbone: 3.0e-4
lr_base: 3.0e-4
weight_decay: 1.0e-8
warmup_steps: 500
schedule: cosine
min_lr: 1.0e-6
clip: 1.0
ema: 0.999
action_stream: action
seed: 0
device: auto
checkpoint_every: 1000
keep_checkpoints: 3
log_every: 50
rerun: true
# Appearance augmentation of the frames the policy sees (stack/train/augment.py), on by
# default since the validation-fabric probe (docs/training.md, "Encoder comparison"):
# with it, unseen fabrics were grasped 14 of 18 times; without it 1 of 18.
jitter_brightness: 0.4
jitter_contrast: 0.4
jitter_saturation: 0.5
jitter_hue: 0.1
crop_scale: 0.8

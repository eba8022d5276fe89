# CoRE-VLA, the embedded default (configs/policies/core_tiny.yaml), trained from scratch.
# The paper's schedule (AdamW, warmup then cosine to a floor, clip 1.0, weight decay 1e-8)
# at this CPU's budget (10k steps at batch 32: DESIGN.md section 13). Unlike the paper's
# pretrained Qwen3-VL, our TinyVL starts from random weights, so the backbone learns at
# the action model's rate instead of 10x slower. Modality dropout (p_drop 0.2) and the
# routing-loss weights (0.01 / 0.01) come from the policy config.
policy: core_tiny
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

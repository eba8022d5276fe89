# Step 2 of the paper's recipe: a trained dense model (dense_tiny.yaml) converted to
# CoRE (each replaced FFN copied into every general expert; fresh modality experts,
# selectors, routers and depth projector) and trained on with depth and modality
# dropout. `init` names the dense run's final checkpoint (docs/training.md). The trained
# parts continue at lower rates; the fresh depth projector ("base") at the full rate.
policy: core_tiny
init: runs/train/dense_tiny/final
steps: 5000
batch: 32
lr_action: 2.0e-4
lr_backbone: 5.0e-5
lr_base: 3.0e-4
weight_decay: 1.0e-8
warmup_steps: 250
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

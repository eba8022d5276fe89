# The embedded default: CoRE-VLA small enough to train in the twin on 2 CPU cores.
# Our own VL encoder (3 cameras at 96 px, 16 px patches, 2 layers of width 128) and a
# 4-layer Action DiT with CoRE blocks at layers 1 and 3 (0-based).
backbone: tiny_vl
cameras: [cam_high, cam_left_wrist, cam_right_wrist]
image_size: 96
patch_size: 16
vl_dim: 128
vl_layers: 2
vl_heads: 4
max_text_tokens: 16
state_dim: 14
action_dim: 14
horizon: 17
num_queries: 8
dit_dim: 128
dit_layers: 4
dit_heads: 4
ffn_hidden: 256
dense: false
core_layers: [1, 3]
capacity_ratio: 0.5
n_general: 4
n_modality: 2
routing_condition: text
uses_depth: true
depth_patch: 16
p_drop: 0.2
lambda_sel: 0.01
lambda_moe: 0.01
euler_steps: 4

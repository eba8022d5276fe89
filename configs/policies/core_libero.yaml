# Paper scale, LIBERO (Appendix table "Implementation and reproducibility details for
# LIBERO"): Qwen3-VL-4B-Instruct backbone (cross-attention dim 2560 = its hidden size),
# Action DiT with 16 layers of hidden 1024, CoRE at layers 2, 4, 6, 8 (1-based in the
# paper; 0-based here), 12 general + 4 modality experts, rho 0.5, conv projector for
# depth with kernel = stride = 28, dropout 0.2, 4 Euler steps. Action dim 7, state dim 7,
# action horizon 8. 32 learnable action queries: the appendix's routing figure numbers the
# action-side tokens 0 = state, 1-32 = queries, 33-40 = the 8 noisy action steps
# (L_a = 41, k = 20). Expert counts follow the table (12 + 4), not that figure's caption
# (ids 0-7 general, 8-11 modality; policy/README.md). Instantiable on torch's meta device
# (policy.count_params).
backbone: qwen3_vl
backbone_path: Qwen/Qwen3-VL-4B-Instruct
qwen_preset: qwen3_vl_4b
image_size: 224
patch_size: 28
depth_patch: 28
cameras: [agentview, wrist]
state_dim: 7
action_dim: 7
horizon: 8
num_queries: 32
dit_dim: 1024
dit_layers: 16
dit_heads: 16
ffn_hidden: 4096
dense: false
core_layers: [1, 3, 5, 7]
capacity_ratio: 0.5
n_general: 12
n_modality: 4
uses_depth: true
p_drop: 0.2
lambda_sel: 0.01
lambda_moe: 0.01
euler_steps: 4
seed: 42

# Paper scale, RoboCasa GR1 (Appendix table for GR1 Tabletop): Qwen3-VL-4B backbone,
# Action DiT with 32 layers of hidden 2560, cross-attention dim 2560, CoRE at layers
# 8, 10, ..., 22 (1-based), 32 general + 8 modality experts, action dim 29, state dim 58,
# action horizon 16. 32 learnable action queries (from core_libero), as the appendix's
# GR1 routing figure numbers the tokens (0 = state, 1-32 = queries, 33-48 = the 16 action
# steps: L_a = 49, k = 24). Expert counts follow the table (32 + 8), not that caption
# (ids 0-23 general, 24-31 modality; policy/README.md).
base: core_libero
cameras: [ego_view]
state_dim: 58
action_dim: 29
horizon: 16
dit_dim: 2560
dit_layers: 32
dit_heads: 32
ffn_hidden: 10240
core_layers: [7, 9, 11, 13, 15, 17, 19, 21]
n_general: 32
n_modality: 8

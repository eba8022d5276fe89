# Paper scale, RoboCasa GR1 (Appendix table for GR1 Tabletop): Qwen3-VL-4B backbone,
# Action DiT with 32 layers of hidden 2560, cross-attention dim 2560, CoRE at layers
# 8, 10, ..., 22 (1-based), 32 general + 8 modality experts, action dim 29, state dim 58,
# action horizon 16.
base: core_libero
cameras: [ego_view]
state_dim: 58
action_dim: 29
horizon: 16
num_queries: 15
dit_dim: 2560
dit_layers: 32
dit_heads: 32
ffn_hidden: 10240
core_layers: [7, 9, 11, 13, 15, 17, 19, 21]
n_general: 32
n_modality: 8

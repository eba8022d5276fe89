# Paper-scale CoRE-VLA for bimanual ALOHA: the LIBERO architecture (Qwen3-VL-4B, DiT 16 x
# 1024, CoRE at layers 2, 4, 6, 8 with 12 + 4 experts) with ALOHA's three cameras,
# 14-d state and action, and a 1 s chunk at 50 Hz. 32 learnable queries as in the
# paper's figures, from core_libero (L_a = 1 + 32 + 50 = 83, k = 41).
base: core_libero
cameras: [cam_high, cam_left_wrist, cam_right_wrist]
state_dim: 14
action_dim: 14
horizon: 50

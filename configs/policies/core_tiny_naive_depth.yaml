# Ablation rows 3-4 ("naive depth"): depth tokens in C, but no modality dropout and no
# modality-specialized experts; evaluate with and without depth at inference.
base: core_tiny
n_general: 8
n_modality: 0
p_drop: 0.0

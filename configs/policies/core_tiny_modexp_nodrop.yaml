# Ablation rows 7-8: modality-specialized experts, no modality dropout.
base: core_tiny
p_drop: 0.0

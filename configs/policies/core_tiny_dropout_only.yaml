# Ablation rows 5-6: depth with modality dropout, general experts only.
base: core_tiny
n_general: 8
n_modality: 0
p_drop: 0.2

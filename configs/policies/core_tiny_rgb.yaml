# Ablation row 2: task-intent routing over general experts, RGB + language only.
base: core_tiny
uses_depth: false
n_general: 8
n_modality: 0

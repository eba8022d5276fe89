# The ablation baseline (paper Table "ablation", row 1): the same code with no routing,
# one FFN and dense cross-attention in every layer, RGB + language + proprioception.
base: core_tiny
dense: true
n_general: 1
n_modality: 0
uses_depth: false

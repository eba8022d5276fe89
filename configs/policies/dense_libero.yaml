# The dense Action DiT at LIBERO scale (no routing, one FFN per layer): the reference
# for the paper-scale FLOP and wall-time ratios.
base: core_libero
dense: true
n_general: 1
n_modality: 0

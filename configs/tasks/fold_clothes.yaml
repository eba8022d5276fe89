# Fold a T-shirt with both arms (paper: Clothes-Folding, the training task; four 25-point
# subgoals: left sleeve, right sleeve, first and second garment fold).
name: fold_clothes
prompt: fold the t-shirt
episode_s: 42.0        # the scripted expert plans 35.0 s (7.6 s of it a re-lay, still unless needed)
settle_s: 1.0          # success must hold this long before the episode ends early
default_policy: scripted  # until a trained checkpoint ships
twin: {}               # twin.tasks.fold_clothes.ClothesParams overrides (colour, shape, ...)

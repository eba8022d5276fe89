# Fold a T-shirt with both arms (paper: Clothes-Folding, the training task; four 25-point
# subgoals: left sleeve, right sleeve, first and second garment fold).
name: fold_clothes
prompt: fold the t-shirt
episode_s: 63.0        # the scripted expert plans up to 62.8 s (sleeve redos 2 x 8.1 s, settles 2 x 1.5 s, re-lays 2 x 7.6 s: only where needed)
settle_s: 1.0          # success must hold this long before the episode ends early
default_policy: scripted  # until a trained checkpoint ships
twin: {}               # twin.tasks.fold_clothes.ClothesParams overrides (colour, shape, ...)

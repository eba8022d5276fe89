# Fold a cloth in half with both arms (paper: Fabric-Folding; 50 grasp+lift, 50 fold).
name: fold
prompt: fold the cloth in half
episode_s: 25.0        # time limit (simulated seconds)
settle_s: 1.0          # success must hold this long before the episode ends early
# The policy `stack run` uses when --policy is left out: a checkpoint path relative to
# the repository, or `scripted` until a trained checkpoint ships.
default_policy: policy/weights/fold_core_tiny
twin: {}               # twin.tasks.fold.FoldParams overrides (colour, size, stiffness, ...)

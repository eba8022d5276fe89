# Pick a cucumber and an eggplant from the basket's upper layer onto the plate
# (paper: Vegetables-Picking; four 25-point subgoals).
name: pick_vegetables
prompt: pick the cucumber and the eggplant from the basket and place them on the plate
episode_s: 30.0
settle_s: 1.0
default_policy: scripted
twin: {}               # twin.tasks.pick_vegetables.PickParams overrides

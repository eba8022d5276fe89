# The paper's real-world table, its modality analysis, measured in the twin (issue #22,
# items 4 and 5): `stack results --spec configs/results/paper_table.yaml --out
# runs/results --markdown docs/results.md` (add --resume to go on after a stop).
#
# The checkpoints below are the ones issue #22 item 3 ships (one multi-task CoRE-VLA, the
# dense baseline, the naive-depth model); until they are under policy/weights/ the
# command stops at its first cell with one line naming the missing checkpoint.
# Cost: 9 rows x 3 tasks x 40 rollouts = 1080 episodes; at the 15-77 s of wall time per
# rollout twin/README.md measures for the shipped policy (2 cores, loaded), some 5-12 h
# over 2 workers: an estimate, not measured with these checkpoints. --resume goes on
# after a stop, rollout by rollout.
title: CoRE-VLA on the twin benchmark (issue 22)
robot: aloha_twin
# Fresh seeds: demonstrations count from 0, `stack eval` from 10000, and the seeds the
# docs name up to 64005 (docs/training.md, twin/README.md: checkpoint choices, expert
# tuning, the fabric baseline) informed earlier choices; nothing has looked at 70000 on.
# Keep choosing on seeds below it: a table seed looked at before a choice is not fresh.
seed: 70000
episodes: 40          # per cell; the fabric task runs 4 seeds on each of its 10 fabrics
min_rollouts: 40      # the issue's bar: intervals that can tell the rows apart
tasks:
  - id: clothes
    task: fold_clothes
    label: Clothes-Folding
  - id: vegetables
    task: pick_vegetables
    label: Vegetables-Picking
  - id: fabric
    task: fold
    label: Fabric-Folding (zero-shot, the catalog's eval split)
    fabrics: eval     # the 10 unseen fabrics of configs/fabrics.yaml
    episodes: 4       # per fabric: 40 rollouts per cell
rows:
  - id: dense
    label: dense Action DiT, no depth
    policy: policy/weights/dense_multitask
    depth: false
  - id: naive_depth
    label: naive depth, camera depth
    policy: policy/weights/naive_depth_multitask
    depth: true
    depth_model: camera
  - id: naive_nodepth
    label: naive depth, without depth
    policy: policy/weights/naive_depth_multitask
    depth: false
  - id: core_nodepth
    label: CoRE-VLA, without depth
    policy: policy/weights/core_multitask
    depth: false
  - id: core_camera
    label: CoRE-VLA, camera depth model
    policy: policy/weights/core_multitask
    depth: true
    depth_model: camera
  - id: core_truth
    label: CoRE-VLA, ground-truth depth
    policy: policy/weights/core_multitask
    depth: true
    depth_model: truth
  # depth lost at T (seconds on the robot clock), for "nothing lost when depth drops
  # mid-episode" and the curve of score against the share of frames with depth
  - id: core_drop_4s
    label: CoRE-VLA, camera depth lost at 4 s
    policy: policy/weights/core_multitask
    depth: true
    depth_model: camera
    faults: ["depth:*:drop@4.0"]
  - id: core_drop_10s
    label: CoRE-VLA, camera depth lost at 10 s (mid-episode)
    policy: policy/weights/core_multitask
    depth: true
    depth_model: camera
    faults: ["depth:*:drop@10.0"]
  - id: core_drop_18s
    label: CoRE-VLA, camera depth lost at 18 s
    policy: policy/weights/core_multitask
    depth: true
    depth_model: camera
    faults: ["depth:*:drop@18.0"]
comparisons:
  - {name: "CoRE-VLA with vs without depth", a: core_camera, b: core_nodepth}
  - {name: "CoRE-VLA vs dense (no depth)", a: core_nodepth, b: dense}
  - {name: "CoRE-VLA (camera depth) vs dense", a: core_camera, b: dense}
  - {name: "naive depth, on vs off", a: naive_depth, b: naive_nodepth}
  - {name: "depth lost mid-episode vs kept", a: core_drop_10s, b: core_camera}
  - {name: "camera depth vs ground truth", a: core_camera, b: core_truth}
modality:
  core: {with_depth: core_camera, without_depth: core_nodepth}
  naive: {with_depth: naive_depth, without_depth: naive_nodepth}
  curve: [core_nodepth, core_drop_4s, core_drop_10s, core_drop_18s, core_camera]
paper:
  note: "the paper's real-robot table (issue 22), 20 rollouts per cell: score / SR %"
  rows:
    dense: {vegetables: [57.5, 35], clothes: [67.5, 30], fabric: [62.5, 50]}
    core_nodepth: {vegetables: [77.5, 65], clothes: [77.5, 50], fabric: [75.0, 70]}
    core_camera: {vegetables: [78.8, 70], clothes: [78.8, 65], fabric: [87.5, 80]}

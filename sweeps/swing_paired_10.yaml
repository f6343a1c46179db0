# The rest of sweeps/swing_paired.yaml's 10 mm cells (the forward walk, marking time, turning,
# the side step), run on their own after sweeps/swing_paired_15.yaml:
#   hubowalk sweep sweeps/swing_paired_10.yaml -o swing_paired_10/
# 4 plans x 100 seeds = 400 runs.
name: swing height on, claim seeds 0-99, 10 mm, the plans the first sweep did not reach
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/turning.yaml
  - ../plans/side_step.yaml
seeds: 100
roughness: [0.01]
enable: [[swing_height]]
log: none

# The rest of sweeps/swing_paired.yaml's 15 mm cells (marking time, turning, the side step),
# run on their own when the machine's load left no time for the whole of it:
#   hubowalk sweep sweeps/swing_paired_15.yaml -o swing_paired_15/
# 3 plans x 100 seeds = 300 runs.
name: swing height on, claim seeds 0-99, 15 mm, the plans the first sweep did not reach
plans:
  - ../plans/marking_time.yaml
  - ../plans/turning.yaml
  - ../plans/side_step.yaml
seeds: 100
roughness: [0.015]
enable: [[swing_height]]
log: none

# The swing height controller (its clearance, default gains: no trip reflex) on the claim seeds
# 0-99 at 15 and 10 mm, to pair course for course with the default controllers' table
# (sweeps/robustness_all_on.yaml on the same code otherwise):
#   hubowalk sweep sweeps/swing_paired.yaml -o swing_paired/
#   python benchmarks/paired.py robustness_all_on/results.csv swing_paired/results.csv --roughness 0.015
# 5 plans x 2 levels x 100 seeds = 1000 runs; the fast walk first.
name: swing height on, claim seeds 0-99
plans:
  - ../plans/fast_walk.yaml
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/turning.yaml
  - ../plans/side_step.yaml
seeds: 100
roughness: [0.015, 0.01]
enable: [[swing_height]]
log: none

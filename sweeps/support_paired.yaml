# The support controller on the 100 seeded courses per plan of the README's table (seeds
# 0-99), at 10 and 15 mm; paired course for course with the default controllers' runs of
# sweeps/robustness_all_on.yaml (the same plan, seed and roughness):
#   hubowalk sweep sweeps/support_paired.yaml -o support_paired/
#   python benchmarks/paired.py robustness_all_on/results.csv support_paired/results.csv
# 5 plans x 2 levels x 100 seeds = 1000 runs.
name: support controller, paired with the default controllers
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01, 0.015]
enable: [[support]]
log: none

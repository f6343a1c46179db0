# The support controller on and off on the 100 seeded courses per plan of the README's table
# (seeds 0-99), at 10 and 15 mm, course for course (the same plan, seed and roughness; the
# `disabled` column tells the two apart):
#   hubowalk sweep sweeps/support_paired.yaml -o support_paired/
#   python benchmarks/ablation_table.py support_paired/results.csv
# 5 plans x 2 levels x 2 sets x 100 seeds = 2000 runs.
name: support controller on and off, paired
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01, 0.015]
disable: [[], [support]]
log: none

# The claim: the support controller's heel-pivot gain (support_gains.heel 1.0) on the 100
# seeded courses per plan of the README's table (seeds 0-99) at 10 and 15 mm, paired course
# for course with the same courses' runs of the defaults (sweeps/robustness_all_on.yaml):
#   hubowalk sweep sweeps/sagittal_paired.yaml -o sagittal_paired/
#   python benchmarks/paired.py robustness_all_on/results.csv sagittal_paired/results.csv \
#       --roughness 0.01     (and 0.015)
# 5 plans x 2 levels x 100 seeds = 1000 runs.
name: support heel-pivot gain, claim seeds
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01, 0.015]
options:
  support_gains.heel: [1.0]
log: none

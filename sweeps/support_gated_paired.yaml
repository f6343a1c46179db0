# The support controller with the stricter gates tried first against flat-floor landings (a
# pivot only 10 mm inside the sole's edge, from 40 % of the weight; the 3 deg of tilt is now
# the default), on the README table's courses at 10 mm; paired with
# sweeps/robustness_all_on.yaml's runs:
#   hubowalk sweep sweeps/support_gated_paired.yaml -o support_gated_paired/
#   python benchmarks/paired.py robustness_all_on/results.csv support_gated_paired/results.csv --roughness 0.01
# 5 plans x 100 seeds = 500 runs.
name: support controller gated off flat floors, paired with the default controllers
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01]
options:
  support_gains.inside: 0.01
  support_gains.load: 0.4
  support_gains.tilt: 0.052
log: none

# The shipped heel-pivot gain (heel 1.0 with its 20 mm CoP gate, the defaults) on the fast
# walk's claim courses (seeds 0-99) at 10 and 15 mm, where the ungated gain's claim fell more
# at 10 mm (17 against 10); paired with the defaults before it (robustness_all_on.yaml).
#   hubowalk sweep sweeps/sagittal_paired_gated_fast.yaml -o sagittal_paired_gated_fast/
# 2 levels x 100 seeds = 200 runs.
name: support heel gain with its CoP gate, the fast walk's claim courses
plans:
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01, 0.015]
options:
  support_gains.heel: [1.0]
  support_gains.heel_inside: [0.02]
log: none

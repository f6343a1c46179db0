# The heel-pivot gain with its CoP gate (support_gains.heel 1.0, heel_inside 20 mm: chosen on
# the flat floor, after the claim of the ungated gain) on the tuning seeds 100-149 at 10 and
# 15 mm, paired with the defaults' and sagittal_tune.yaml's runs of the same courses.
#   hubowalk sweep sweeps/sagittal_tune_gated.yaml -o sagittal_tune_gated/
# 5 plans x 2 levels x 50 seeds = 500 runs.
name: support heel gain with the CoP gate, tuning seeds
plans:
  - ../plans/fast_walk.yaml
  - ../plans/turning.yaml
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149]
roughness: [0.01, 0.015]
options:
  support_gains.heel: [1.0]
  support_gains.heel_inside: [0.02]
log: none

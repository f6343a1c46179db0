# Sagittal balance, the tuning seeds 100-149 at 10 and 15 mm: the support controller's
# heel-pivot gain (support_gains.heel: the DCM error backward taken back while a loaded sole
# stands toe-up, its heel hanging), paired course for course with the defaults' runs of the
# same courses (heel 0 is the defaults' value; seeds 100-199 of those were run apart).
#   hubowalk sweep sweeps/sagittal_tune.yaml -o sagittal_tune/
# 5 plans x 2 levels x 50 seeds = 500 runs.
name: support heel gain, tuning seeds
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149]
roughness: [0.01, 0.015]
options:
  support_gains.heel: [1.0]
log: none

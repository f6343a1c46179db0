# The ground a landing foot found (landing.py), the tuning set: seeds 100-149 (not the 0-99 of
# the claim), paired with the default controllers' runs of the same courses.
# 5 plans x 2 levels x 50 seeds = 500 runs.
#   hubowalk sweep sweeps/ground_tune.yaml -o ground_tune/
# ground_found is a default (its table's A and B were earlier versions: A read the mean of the
# sole's contacts, B the highest without the filter of the robot's own contacts).
name: ground found at landings, tuning seeds
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149]
roughness: [0.01, 0.015]
disable: [[]]
log: none

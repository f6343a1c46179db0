# The landing controllers on rough ground, the tuning set: seeds 100-139 (not the 0-99 of the
# claim), paired with the default controllers' runs of the same courses (this sweep without
# its enable: line).
# 5 plans x 2 levels x 40 seeds = 400 runs.
#   hubowalk sweep sweeps/landing_tune.yaml -o landing_tune/
name: landing controllers on rough ground, tuning seeds
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136, 137, 138, 139]
roughness: [0.01, 0.015]
enable: [[load_transfer]]
log: none

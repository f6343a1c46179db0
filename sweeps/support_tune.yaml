# The support controller on and off on the tuning seeds 100-139 at 10 mm, course for course.
# 5 plans x 40 seeds x 2 sets = 400 runs.
#   hubowalk sweep sweeps/support_tune.yaml -o support_tune/
name: support controller, tuning seeds
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136, 137, 138, 139]
roughness: [0.01]
disable: [[], [support]]
log: none

# The swing height controller's clearance alone (no trip reflex: swing_gains.trip 0) on the
# tuning seeds 100-159 at 15 mm, the fast walk and the forward walk; pair course for course
# with the default controllers' sweep of the same seeds (sweeps/swing_tune.yaml measured the
# trip reflex, alone and with the clearance):
#   hubowalk sweep sweeps/swing_tune_clear.yaml -o swing_tune_clear/
# 2 plans x 60 seeds = 120 runs.
name: swing height's clearance alone, tuning seeds 100-159, 15 mm
plans:
  - ../plans/fast_walk.yaml
  - ../plans/forward_walk.yaml
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149, 150, 151, 152, 153, 154, 155, 156, 157, 158, 159]
roughness: [0.015]
enable: [[swing_height]]
options:
  swing_gains.trip: [0.0]
log: none

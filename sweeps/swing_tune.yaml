# The swing height controller on tuning seeds 100-159 at 15 mm, the fast walk and the forward
# walk, two versions: the trip reflex alone (gain 0) and with the clearance taken back from
# the measured ankle height beyond the dead band (gain 1). Pair course for course with the
# default controllers' sweep of the same seeds (no swing height):
#   hubowalk sweep sweeps/swing_tune.yaml -o swing_tune/
# 2 plans x 60 seeds x 2 versions = 240 runs (the machine's load allowed no more).
name: swing height, tuning seeds 100-159, 15 mm
plans:
  - ../plans/fast_walk.yaml
  - ../plans/forward_walk.yaml
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149, 150, 151, 152, 153, 154, 155, 156, 157, 158, 159]
roughness: [0.015]
enable: [[swing_height]]
options:
  swing_gains.gain: [0.0, 1.0]
log: none

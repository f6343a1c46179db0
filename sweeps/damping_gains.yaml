# A gain grid: the damping controller's roll and pitch gains (1.0 and 0.6 as coded on HUBO),
# each scaled, on the forward walk over 5 mm roughness (at 10 mm it falls most of the time);
# `hubowalk plot DIR -o grid.png` draws the success rate over the grid as a heat map.
# 3 x 3 gains x 20 seeds = 180 runs.
name: damping gains on 5 mm roughness
plans: [../plans/forward_walk.yaml]
seeds: 20
roughness: 0.005
options:
  damping_gains:
    gain_roll: [0.5, 1.0, 1.5]
    gain_pitch: [0.3, 0.6, 0.9]
log: none

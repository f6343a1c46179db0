# The servo velocity feed-forward (velocity_feedforward, opt-in) on rough ground: the 100
# claim seeds at 10 mm with it switched on, paired course by course against the same sweep of
# the defaults (sweeps/robustness_all_on.yaml's 10 mm rows). 5 plans x 100 seeds = 500 runs.
#   hubowalk sweep sweeps/velocity_feedforward_10mm.yaml -o velocity_feedforward_10mm/
name: servo velocity feed-forward on rough ground
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01]
enable: [[velocity_feedforward]]
log: none
